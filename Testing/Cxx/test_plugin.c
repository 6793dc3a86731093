/* The plugin entry point (plugin/avm_plugin.c): the table the viewer loads holds every function
 * of AVM_PLUGIN_FUNCTIONS, each the library's avm_<name>, and a host of another interface
 * version gets NULL and a reason naming both versions. */
#include <stdio.h>
#include <string.h>

#include "avm/avm_plugin.h"
#include "avm_test.h"

int main(void) {
  char reason[256] = "unset";
  const AvmPluginApi* api = avm_plugin_entry(AVM_PLUGIN_INTERFACE_VERSION, reason, sizeof reason);
  AVM_CHECK(api != NULL && reason[0] == '\0');
  if (!api) return AVM_TEST_EXIT_CODE();
  AVM_CHECK(api->interface_version == AVM_PLUGIN_INTERFACE_VERSION);
  AVM_CHECK(api->struct_size == sizeof(AvmPluginApi));
  AVM_CHECK(strcmp(api->module_version, avm_version_string()) == 0);
  int members = 0;
#define CHECK_MEMBER(ret, name, params)                                                     \
  AVM_CHECK_MSG(api->name == avm_##name, "table entry %s is not avm_%s", #name, #name); \
  ++members;
  AVM_PLUGIN_FUNCTIONS(CHECK_MEMBER)
#undef CHECK_MEMBER
  /* the table is the three header fields and one pointer per listed function, nothing else */
  AVM_CHECK(sizeof(AvmPluginApi) == 2 * sizeof(uint32_t) + sizeof(const char*) + (size_t)members * sizeof(void (*)(void)));
  AVM_CHECK(avm_plugin_entry(AVM_PLUGIN_INTERFACE_VERSION + 1, reason, sizeof reason) == NULL);
  char want[64];
  snprintf(want, sizeof want, "version %u", (unsigned)AVM_PLUGIN_INTERFACE_VERSION + 1);
  AVM_CHECK_CONTAINS(reason, want);
  AVM_CHECK(avm_plugin_entry(0, NULL, 0) == NULL);
  return AVM_TEST_EXIT_CODE();
}
