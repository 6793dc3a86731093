/* A small quad template (fast to build and to search) with every component, node set and
 * landmark, for the tests of evaluation and of the spatial index. Include after avm_test.h. */
#ifndef AVM_TEST_SMALL_TEMPLATE_H
#define AVM_TEST_SMALL_TEMPLATE_H

#include "avm/avm_template.h"

static inline AvmQuadMesh* small_template(AvmContext* ctx, int wall_columns) {
  AvmTemplateParams p;
  avm_template_params_default(&p);
  p.wall_columns = wall_columns;
  p.wall_rows_below = 4;
  p.wall_rows_above = 4;
  p.leaflet_u = 11;
  p.leaflet_v = 6;
  AvmQuadMesh* m = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, &p, NULL, &m), AVM_OK);
  return m;
}

#endif
