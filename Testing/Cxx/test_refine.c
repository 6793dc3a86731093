/* avm_infer_refine (avm_refine.h) on generated CTs: a mesh moved off the case's true surfaces comes
 * back closer to them, the right mesh moves little, a CT without contrast moves nothing, the result
 * is the same bit for bit on a second run, bad input is refused with the mesh unchanged.
 *
 * The right mesh is the template generated with the case's own valve shape (family 1: the
 * parametric valve the synthetic surfaces and CT come from) in the case's pose. About 10-20 s of
 * CPU time (three CTs rendered, seven refinements). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_evaluate.h"
#include "avm/avm_refine.h"
#include "avm/avm_synth.h"
#include "avm/avm_template.h"
#include "avm_test.h"

/* Template of the case's shape mapped to LPS. */
static AvmQuadMesh* right_mesh(AvmContext* ctx, const AvmSynthCase* c) {
  AvmTemplateParams tp;
  avm_template_params_default(&tp);
  AvmQuadMesh* m = NULL;
  if (avm_template_generate(ctx, &tp, &c->shape, &m) != AVM_OK) return NULL;
  size_t n = avm_quadmesh_point_count(m);
  double* x = malloc(3 * n * sizeof(double));
  for (size_t i = 0; i < n; ++i) avm_synth_valve_to_lps(c, avm_quadmesh_points(m) + 3 * i, x + 3 * i);
  avm_quadmesh_set_points(ctx, m, x);
  free(x);
  return m;
}

/* Mean distance of each component's nodes to the case's surface of that component: out[0] wall,
 * out[1] the three leaflets, out[2] all nodes. */
static void surface_distance(AvmContext* ctx, const AvmQuadMesh* m, AvmSurface* const surf[AVM_COMPONENT_COUNT],
                             double out[3]) {
  double sum[2] = {0, 0};
  size_t cnt[2] = {0, 0};
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const AvmComponentGrid* g = avm_quadmesh_find_grid(m, c);
    size_t n = (size_t)g->nu * g->nv;
    double* d = malloc(n * sizeof(double));
    AVM_CHECK_STATUS(avm_distances_to_surface(ctx, surf[c], n, avm_quadmesh_points(m) + 3 * (size_t)g->first_node, d),
                     AVM_OK);
    for (size_t i = 0; i < n; ++i) sum[c > 0] += d[i];
    cnt[c > 0] += n;
    free(d);
  }
  out[0] = sum[0] / cnt[0];
  out[1] = sum[1] / cnt[1];
  out[2] = (sum[0] + sum[1]) / (cnt[0] + cnt[1]);
}

/* Each node moved along its area-weighted normal by a smooth field of 0.8-2.0 mm (sign per
 * component: the wall inwards and outwards in turn around the root, the leaflets one way). */
static void perturb(AvmContext* ctx, AvmQuadMesh* m, double amplitude) {
  size_t n = avm_quadmesh_point_count(m), nq = avm_quadmesh_quad_count(m);
  const double* p = avm_quadmesh_points(m);
  const int32_t* q = avm_quadmesh_quads(m);
  double* nrm = calloc(3 * n, sizeof(double));
  double* x = malloc(3 * n * sizeof(double));
  for (size_t k = 0; k < nq; ++k) {
    const int32_t* v = q + 4 * k;
    double a[3], b[3], c[3];
    for (int d = 0; d < 3; ++d) a[d] = p[3 * v[2] + d] - p[3 * v[0] + d], b[d] = p[3 * v[3] + d] - p[3 * v[1] + d];
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
    for (int j = 0; j < 4; ++j)
      for (int d = 0; d < 3; ++d) nrm[3 * v[j] + d] += c[d];
  }
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const AvmComponentGrid* g = avm_quadmesh_find_grid(m, c);
    for (int32_t j = 0; j < g->nv; ++j)
      for (int32_t i = 0; i < g->nu; ++i) {
        size_t id = (size_t)g->first_node + (size_t)j * g->nu + i;
        double* nn = nrm + 3 * id;
        double len = sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]);
        double u = (double)i / g->nu, v = (double)j / (g->nv - 1);
        double s = c == 0 ? sin(2 * 3.14159265358979 * 3 * u) : 1.0;
        double delta = amplitude * s * (0.6 + 0.4 * cos(3.14159265358979 * v));
        for (int d = 0; d < 3; ++d) x[3 * id + d] = p[3 * id + d] + (len > 0 ? delta * nn[d] / len : 0.0);
      }
  }
  avm_quadmesh_set_points(ctx, m, x);
  free(x);
  free(nrm);
}

static double max_move(const AvmQuadMesh* a, const AvmQuadMesh* b) {
  double mx = 0;
  const double *p = avm_quadmesh_points(a), *r = avm_quadmesh_points(b);
  for (size_t i = 0; i < avm_quadmesh_point_count(a); ++i) {
    double dx = p[3 * i] - r[3 * i], dy = p[3 * i + 1] - r[3 * i + 1], dz = p[3 * i + 2] - r[3 * i + 2];
    mx = fmax(mx, sqrt(dx * dx + dy * dy + dz * dz));
  }
  return mx;
}

static void one_case(AvmContext* ctx, uint64_t seed, int family_case, int check_determinism) {
  AvmSynthCase c;
  avm_synth_sample_case(seed, family_case, &c);
  AvmVolume *ct = NULL, *labels = NULL;
  AvmSurface* surf[AVM_COMPONENT_COUNT] = {0};
  AvmSynthOptions so;
  avm_synth_options_default(&so);
  AVM_CHECK_STATUS(avm_synth_render_ct(ctx, &c, &ct, &labels), AVM_OK);
  AVM_CHECK_STATUS(avm_synth_case_surfaces(ctx, &so, &c, surf), AVM_OK);
  AvmQuadMesh* right = right_mesh(ctx, &c);
  AVM_CHECK(right != NULL);
  if (!ct || !surf[0] || !right) return;

  double d_right[3], d_right_after[3], d_off[3], d_back[3];
  surface_distance(ctx, right, surf, d_right);
  /* the right mesh: it stays (little motion, no loss of fidelity) */
  AvmQuadMesh* m = avm_quadmesh_clone(ctx, right);
  AvmRefineReport rep;
  AVM_CHECK_STATUS(avm_infer_refine(ctx, ct, NULL, m, &rep, NULL, NULL), AVM_OK);
  surface_distance(ctx, m, surf, d_right_after);
  printf("seed %llu case %d (noise %.0f HU): right mesh %.3f mm from the surfaces (wall %.3f, leaflets %.3f) -> %.3f "
         "(%.3f, %.3f); moved %.3f mm mean, %.3f max; blood %.0f dark %.0f noise %.1f; evidence wall %zu/%zu leaflets "
         "%zu/%zu; %.2f s\n",
         (unsigned long long)seed, family_case, c.noise_sd_hu, d_right[2], d_right[0], d_right[1], d_right_after[2],
         d_right_after[0], d_right_after[1], rep.mean_move_mm, rep.max_move_mm, rep.blood_hu, rep.dark_hu,
         rep.noise_hu, rep.wall_evidence, rep.wall_nodes, rep.leaflet_evidence, rep.leaflet_nodes, rep.seconds);
  AVM_CHECK_MSG(rep.mean_move_mm < 0.35, "the right mesh moved %.3f mm on average", rep.mean_move_mm);
  AVM_CHECK_MSG(d_right_after[2] < d_right[2] + 0.15, "the right mesh went from %.3f to %.3f mm", d_right[2],
                d_right_after[2]);
  AVM_CHECK_MSG(rep.wall_evidence > rep.wall_nodes / 2, "evidence on %zu of %zu wall nodes", rep.wall_evidence,
                rep.wall_nodes);
  AVM_CHECK(rep.blood_hu > rep.dark_hu);
  avm_quadmesh_destroy(m);

  /* moved off the surfaces: it comes back */
  m = avm_quadmesh_clone(ctx, right);
  perturb(ctx, m, 1.5);
  surface_distance(ctx, m, surf, d_off);
  AvmQuadMesh* first = avm_quadmesh_clone(ctx, m);
  AVM_CHECK_STATUS(avm_infer_refine(ctx, ct, NULL, m, &rep, NULL, NULL), AVM_OK);
  surface_distance(ctx, m, surf, d_back);
  printf("  perturbed %.3f mm (wall %.3f, leaflets %.3f) -> refined %.3f (%.3f, %.3f)\n", d_off[2], d_off[0], d_off[1],
         d_back[2], d_back[0], d_back[1]);
  AVM_CHECK_MSG(d_back[0] < 0.65 * d_off[0], "wall: %.3f -> %.3f mm", d_off[0], d_back[0]);
  AVM_CHECK_MSG(d_back[1] < 0.85 * d_off[1], "leaflets: %.3f -> %.3f mm", d_off[1], d_back[1]);
  AVM_CHECK_MSG(d_back[2] < 0.6 * d_off[2], "all: %.3f -> %.3f mm", d_off[2], d_back[2]);
  if (check_determinism) { /* one thread, no randomness: the same mesh bit for bit */
    AVM_CHECK_STATUS(avm_infer_refine(ctx, ct, NULL, first, NULL, NULL, NULL), AVM_OK);
    AVM_CHECK(memcmp(avm_quadmesh_points(first), avm_quadmesh_points(m),
                     3 * avm_quadmesh_point_count(m) * sizeof(double)) == 0);
  }
  avm_quadmesh_destroy(first);
  avm_quadmesh_destroy(m);
  avm_quadmesh_destroy(right);
  avm_volume_destroy(ct);
  avm_volume_destroy(labels);
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) avm_surface_destroy(surf[k]);
}

static int progress_calls;
static void count_progress(void* user, int32_t iteration, int32_t iterations, double mean_move_mm, size_t ev) {
  (void)user, (void)mean_move_mm, (void)ev;
  AVM_CHECK(iteration >= 1 && iteration <= iterations);
  ++progress_calls;
}

/* No contrast, no evidence: nothing moves; bad input is refused and leaves the mesh as it was. */
static void no_evidence_and_bad_input(AvmContext* ctx) {
  AvmSynthCase c;
  avm_synth_sample_case(7u, 0, &c);
  AvmQuadMesh* m = right_mesh(ctx, &c);
  AvmQuadMesh* orig = avm_quadmesh_clone(ctx, m);
  int32_t dims[3] = {120, 120, 100};
  double sp[3] = {0.8, 0.8, 0.8}, org[3];
  for (int d = 0; d < 3; ++d) org[d] = c.translation[d] - 0.5 * sp[d] * (dims[d] - 1);
  AvmVolume* flat = avm_volume_create(ctx, dims, sp, org, NULL);
  float* v = avm_volume_voxels(flat);
  for (size_t i = 0; i < (size_t)dims[0] * dims[1] * dims[2]; ++i) v[i] = 250.0f;
  AvmRefineReport rep;
  AvmRefineParams p;
  avm_refine_params_default(&p);
  p.iterations = 2;
  p.attachment = 0; /* without the ties (which pull the leaflets' attachment rows onto the wall's) */
  progress_calls = 0;
  AVM_CHECK_STATUS(avm_infer_refine(ctx, flat, &p, m, &rep, count_progress, NULL), AVM_OK);
  AVM_CHECK(progress_calls == 2 && rep.iterations == 2);
  AVM_CHECK(rep.wall_evidence == 0 && rep.leaflet_evidence == 0);
  AVM_CHECK_MSG(max_move(m, orig) < 1e-9, "moved %.3g mm on a flat CT", max_move(m, orig));
  p.attachment = 10; /* with them, only the template's own attachment gaps close */
  AVM_CHECK_STATUS(avm_infer_refine(ctx, flat, &p, m, &rep, NULL, NULL), AVM_OK);
  AVM_CHECK_MSG(max_move(m, orig) < 0.05, "moved %.3g mm on a flat CT", max_move(m, orig));
  avm_quadmesh_destroy(orig);
  orig = avm_quadmesh_clone(ctx, m);

  p.iterations = 0;
  AVM_CHECK_STATUS(avm_infer_refine(ctx, flat, &p, m, NULL, NULL, NULL), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "iterations");
  avm_refine_params_default(&p);
  p.wall_search_mm = 50;
  AVM_CHECK_STATUS(avm_infer_refine(ctx, flat, &p, m, NULL, NULL, NULL), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "wall_search_mm");
  AVM_CHECK_STATUS(avm_infer_refine(ctx, NULL, NULL, m, NULL, NULL, NULL), AVM_ERR_INVALID_ARGUMENT);
  double quad_pts[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  int32_t quad[4] = {0, 1, 2, 3};
  AvmQuadMesh* plain = avm_quadmesh_create(ctx, 4, quad_pts, 1, quad, NULL);
  AVM_CHECK_STATUS(avm_infer_refine(ctx, flat, NULL, plain, NULL, NULL, NULL), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "grid");
  AVM_CHECK(memcmp(avm_quadmesh_points(plain), quad_pts, sizeof quad_pts) == 0);
  AVM_CHECK_MSG(max_move(m, orig) < 1e-12, "a refused call changed the mesh");
  avm_quadmesh_destroy(plain);
  avm_volume_destroy(flat);
  avm_quadmesh_destroy(orig);
  avm_quadmesh_destroy(m);
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  no_evidence_and_bad_input(ctx);
  one_case(ctx, 20261222u, 0, 1);
  one_case(ctx, 20261222u, 5, 0);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
