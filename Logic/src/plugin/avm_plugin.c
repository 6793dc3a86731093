/* The versioned plugin entry point: one constant table of the library's functions, generated
 * from AVM_PLUGIN_FUNCTIONS (avm_plugin.h). */
#include "avm/avm_plugin.h"

#include <stdio.h>

#define AVM_STR2(x) #x
#define AVM_STR(x) AVM_STR2(x)
#define AVM_VERSION_TEXT AVM_STR(AVM_VERSION_MAJOR) "." AVM_STR(AVM_VERSION_MINOR) "." AVM_STR(AVM_VERSION_PATCH)

/* Every function of AVM_PLUGIN_FUNCTIONS, by name: .name = avm_name. */
#define AVM_PLUGIN_ENTRY(ret, name, params) .name = avm_##name,
static const AvmPluginApi avm_plugin_table = {
  .interface_version = AVM_PLUGIN_INTERFACE_VERSION,
  .struct_size = (uint32_t)sizeof(AvmPluginApi),
  .module_version = AVM_VERSION_TEXT,
  AVM_PLUGIN_FUNCTIONS(AVM_PLUGIN_ENTRY)
};
#undef AVM_PLUGIN_ENTRY

const AvmPluginApi* avm_plugin_entry(uint32_t host_interface_version, char* reason, size_t reason_size) {
  if (host_interface_version != AVM_PLUGIN_INTERFACE_VERSION) {
    if (reason && reason_size > 0)
      snprintf(reason, reason_size,
               "libavm_logic %s implements plugin interface version %u, the host needs version %u",
               avm_version_string(), (unsigned)AVM_PLUGIN_INTERFACE_VERSION, (unsigned)host_interface_version);
    return NULL;
  }
  if (reason && reason_size > 0) reason[0] = '\0';
  return &avm_plugin_table;
}
