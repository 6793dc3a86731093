/* A logic module built for another plugin interface (version 999): the viewer must refuse it. */
#include <avm/avm_plugin.h>

#include <stdio.h>
#include <string.h>

static AvmPluginApi fake_table;

AVM_API const AvmPluginApi* avm_plugin_entry(uint32_t host_interface_version, char* reason, size_t reason_size) {
  if (host_interface_version != 999u) {
    if (reason && reason_size > 0)
      snprintf(reason, reason_size, "fake module implements plugin interface version 999, the host needs version %u",
               (unsigned)host_interface_version);
    return NULL;
  }
  memset(&fake_table, 0, sizeof fake_table);
  fake_table.interface_version = 999u;
  fake_table.struct_size = (uint32_t)sizeof fake_table;
  return &fake_table;
}
