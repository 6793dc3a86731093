/* Private: what the markups reader (avm_markups.c) and writer (avm_markups_write.c) share. */
#ifndef AVM_MARKUPS_INTERNAL_H
#define AVM_MARKUPS_INTERNAL_H

#include "avm/avm_markups.h"
#include "avm_internal.h"

/* The schema id Slicer 5 writes (it kept "master" in the URL for compatibility). */
#define AVM_SLICER_MARKUPS_SCHEMA                                                                      \
  "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/" \
  "markups-schema-v1.0.3.json#"

/* Re-raise the context's current failure with "source: " in front, so messages from the data
 * model (which knows no file) still name the file; returns status. */
AvmStatus avm_markups_fail_in_source(AvmContext* ctx, AvmStatus status, const char* source);

#endif
