/* Fitting benchmark (not a test): fidelity, quality and speed of avm_fit_run() on generated
 * noisy cases with the default template, a side-by-side PyTorch/Adam peer, and scaling with
 * target size. Usage: bench_fit OUT_DIR [cases] [peer_script]. Writes OUT_DIR/fit.json.
 * With AVM_BENCH_ONLY=14,16 (a development aid) only those cases run: no peer, no scaling. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "avm/avm_fit.h"
#include "avm/avm_quality.h"
#include "avm/avm_template.h"
#include "avm_bvh.h"
#include "avm_internal.h"
#include "polyline_distance.h"
#include "fit_test_targets.h"

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static int cmp(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return x < y ? -1 : x > y;
}
static double median(double* v, int n) {
  qsort(v, (size_t)n, sizeof(double), cmp);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

typedef struct Metrics {
  double interior_max, polyline_surface_max, polyline_max, landmark_max, hausdorff, mean_surface;
  double sj_min, angle30, aspect_median;
  double aspect_component_median[4]; /* wall, leaflet0..2 */
} Metrics;

/* Metrics of positions x (template topology) against targets t. */
static Metrics measure(AvmContext* ctx, const AvmQuadMesh* templ, const double* x, const AvmFitTargets* t,
                       const AvmLandmarks* truth) {
  Metrics m;
  memset(&m, 0, sizeof m);
  AvmQuadMesh* mesh = avm_quadmesh_clone(ctx, templ);
  avm_quadmesh_set_points(ctx, mesh, x);
  size_t n = mesh->n_points, nq = mesh->n_quads;
  int* on_curve = calloc(n, sizeof(int));
  for (size_t k = 0; k < mesh->n_sets; ++k) {
    const char* curve = avm_template_target_curve(mesh->sets[k].name);
    if (!curve) continue;
    const AvmPolyline* c = t->curves[avm_fit_curve_index(curve)];
    for (size_t i = 0; i < mesh->sets[k].count; ++i) {
      int32_t id = mesh->sets[k].ids[i];
      on_curve[id] = 1;
      const double best = polyline_distance(c, x + 3 * id);
      if (best > m.polyline_max) m.polyline_max = best;
    }
  }
  int32_t* nc = malloc(n * sizeof(int32_t));
  for (size_t q = 0; q < nq; ++q)
    for (int k = 0; k < 4; ++k) nc[mesh->quads[4 * q + k]] = mesh->component[q];
  double sum = 0;
  for (int c = 0; c < 4; ++c) {
    const AvmSurface* s = t->surfaces[c];
    AvmBvh* b = avm_bvh_build(ctx, s->points, s->n_points, s->triangles, s->n_triangles);
    /* fitted quads split into triangles, for target -> fitted distances */
    size_t cq = 0;
    for (size_t q = 0; q < nq; ++q) cq += mesh->component[q] == c;
    int32_t* tri = malloc(6 * cq * sizeof(int32_t));
    size_t nt = 0;
    for (size_t q = 0; q < nq; ++q)
      if (mesh->component[q] == c) {
        const int32_t* v = mesh->quads + 4 * q;
        int32_t tt[6] = {v[0], v[1], v[2], v[0], v[2], v[3]};
        memcpy(tri + 3 * nt, tt, sizeof tt);
        nt += 2;
      }
    AvmBvh* fb = avm_bvh_build(ctx, x, n, tri, nt);
    for (size_t i = 0; i < n; ++i) {
      if (nc[i] != c) continue;
      double d = avm_bvh_closest(b, x + 3 * i, NULL, NULL);
      sum += d;
      if (on_curve[i]) {
        if (d > m.polyline_surface_max) m.polyline_surface_max = d;
      } else if (d > m.interior_max) {
        m.interior_max = d;
      }
      if (d > m.hausdorff) m.hausdorff = d;
    }
    for (size_t i = 0; i < s->n_points; ++i) {
      double d = avm_bvh_closest(fb, s->points + 3 * i, NULL, NULL);
      if (d > m.hausdorff) m.hausdorff = d;
    }
    avm_bvh_destroy(b);
    avm_bvh_destroy(fb);
    free(tri);
  }
  m.mean_surface = sum / (double)n;
  for (int k = 0; truth && k < 6; ++k) {
    double w[3];
    int32_t node = avm_quadmesh_find_landmark(mesh, avm_valve_landmark_label(k));
    if (node < 0 || !avm_landmarks_find(truth, avm_valve_landmark_label(k), w)) continue;
    const double* g = x + 3 * node;
    double d = sqrt((g[0] - w[0]) * (g[0] - w[0]) + (g[1] - w[1]) * (g[1] - w[1]) + (g[2] - w[2]) * (g[2] - w[2]));
    if (d > m.landmark_max) m.landmark_max = d;
  }
  double* v = malloc(nq * sizeof(double));
  avm_quad_quality(ctx, mesh, AVM_QUAD_SCALED_JACOBIAN, v);
  m.sj_min = avm_stats(v, nq).min;
  avm_quad_quality(ctx, mesh, AVM_QUAD_MIN_ANGLE, v);
  m.angle30 = avm_fraction_at_least(v, nq, 30.0);
  avm_quad_quality(ctx, mesh, AVM_QUAD_ASPECT_RATIO, v);
  m.aspect_median = avm_stats(v, nq).median;
  double* vc = malloc(nq * sizeof(double));
  for (int c = 0; c < 4; ++c) {
    size_t k = 0;
    for (size_t q = 0; q < nq; ++q)
      if (mesh->component[q] == c) vc[k++] = v[q];
    m.aspect_component_median[c] = k ? avm_stats(vc, k).median : 0.0;
  }
  free(vc);
  free(v);
  free(nc);
  free(on_curve);
  avm_quadmesh_destroy(mesh);
  return m;
}

static void print_metrics(FILE* f, const Metrics* m) {
  fprintf(f,
          "\"interior_node_surface_max_mm\":%.6g,\"polyline_node_surface_max_mm\":%.6g,\"polyline_node_max_mm\":%.6g,"
          "\"landmark_max_mm\":%.6g,\"hausdorff_mm\":%.6g,\"mean_node_surface_mm\":%.6g,\"scaled_jacobian_min\":%.6g,"
          "\"fraction_min_angle_ge_30\":%.6g,\"aspect_ratio_median\":%.6g,\"aspect_ratio_median_by_component\":"
          "[%.6g,%.6g,%.6g,%.6g]",
          m->interior_max, m->polyline_surface_max, m->polyline_max, m->landmark_max, m->hausdorff, m->mean_surface,
          m->sj_min, m->angle30, m->aspect_median, m->aspect_component_median[0], m->aspect_component_median[1],
          m->aspect_component_median[2], m->aspect_component_median[3]);
}

/* Case i: ftt_bench_case (fit_test_targets.h, shared with test_fit.c). */
static FitTargetSpec case_spec(int i, size_t triangles, double noise) { return ftt_bench_case(i, triangles, noise); }

/* The grading term's triples for the peer: consecutive nodes along every leaflet grid column
 * (avm_fit_lines.c), as a count then 3 ids each. */
static void write_leaflet_columns(FILE* f, const AvmQuadMesh* templ) {
  int32_t count = 0;
  for (int pass = 0; pass < 2; ++pass) {
    if (pass) fwrite(&count, sizeof count, 1, f);
    for (int c = AVM_COMPONENT_LEAFLET0; c < AVM_COMPONENT_COUNT; ++c) {
      const AvmComponentGrid* g = avm_quadmesh_find_grid(templ, c);
      for (int32_t i = 0; g && i < g->nu; ++i)
        for (int32_t j = 1; j + 1 < g->nv; ++j) {
          int32_t ids[3] = {g->first_node + (j - 1) * g->nu + i, g->first_node + j * g->nu + i,
                            g->first_node + (j + 1) * g->nu + i};
          if (pass)
            fwrite(ids, sizeof ids, 1, f);
          else
            ++count;
        }
    }
  }
}

/* Whether case i is in the comma-separated list. */
static int case_listed(const char* list, int i) {
  for (const char* p = list; *p;) {
    char* end;
    long v = strtol(p, &end, 10);
    if (end == p) return 0;
    if (v == i) return 1;
    p = *end == ',' ? end + 1 : end;
  }
  return 0;
}

int main(int argc, char** argv) {
  const char* out_dir = argc > 1 ? argv[1] : ".";
  int cases = argc > 2 ? atoi(argv[2]) : 20;
  const char* peer = argc > 3 ? argv[3] : NULL;
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* templ = NULL;
  if (avm_template_generate(ctx, NULL, NULL, &templ) != AVM_OK) return 1;
  char path[1024];
  snprintf(path, sizeof path, "%s/fit.json", out_dir);
  FILE* js = fopen(path, "w");
  fprintf(js, "{\"cases\":[\n");
  double* times = malloc(sizeof(double) * (size_t)cases);
  const char* only = getenv("AVM_BENCH_ONLY");
  int timed = 0;
  for (int i = 0; i < cases; ++i) {
    if (only && !case_listed(only, i)) continue;
    double noise = i % 2 ? 0.5 * (0.5 + 0.5 * (i % 4 == 1)) : 0.0; /* even: noise-free; odd: 0.25 or 0.5 mm */
    FitTargetSpec sp = case_spec(i, 100000, noise);
    AvmFitTargets* t = ftt_make(ctx, &sp);
    size_t tris = 0;
    for (int c = 0; c < 4; ++c) tris += t->surfaces[c]->n_triangles;
    AvmQuadMesh* fit = NULL;
    double t0 = now();
    AvmStatus st = avm_fit_run(ctx, templ, t, NULL, NULL, NULL, &fit);
    const double seconds = now() - t0;
    times[timed] = seconds;
    Metrics m = measure(ctx, templ, fit ? fit->points : templ->points, t, t->landmarks);
    fprintf(js, "%s{\"case\":%d,\"noise_mm\":%.3g,\"triangles\":%zu,\"status\":\"%s\",\"fit_seconds\":%.4f,",
            timed ? "," : "", i, noise, tris, avm_status_name(st), seconds);
    ++timed;
    print_metrics(js, &m);
    fprintf(js, "}\n");
    fprintf(stderr,
            "case %d noise %.2f: %.3f s, Hausdorff %.3f mm, interior max %.2g mm, SJmin %.4f, angle>=30 %.4f, aspect %.3f "
            "(wall %.3f, leaflets %.3f %.3f %.3f)\n",
            i, noise, seconds, m.hausdorff, m.interior_max, m.sj_min, m.angle30, m.aspect_median,
            m.aspect_component_median[0], m.aspect_component_median[1], m.aspect_component_median[2],
            m.aspect_component_median[3]);
    if (i == 0 && peer && !only) {
      /* Peer input: template, quads, node components, our boundary positions, target points. */
      snprintf(path, sizeof path, "%s/peer_input.bin", out_dir);
      FILE* f = fopen(path, "wb");
      int32_t hdr[2] = {(int32_t)templ->n_points, (int32_t)templ->n_quads};
      fwrite(hdr, sizeof hdr, 1, f);
      fwrite(templ->points, sizeof(double), 3 * templ->n_points, f);
      fwrite(templ->quads, sizeof(int32_t), 4 * templ->n_quads, f);
      fwrite(templ->component, sizeof(int32_t), templ->n_quads, f);
      int32_t* is_b = calloc(templ->n_points, sizeof(int32_t));
      for (size_t k = 0; k < templ->n_sets; ++k)
        if (avm_template_target_curve(templ->sets[k].name))
          for (size_t j = 0; j < templ->sets[k].count; ++j) is_b[templ->sets[k].ids[j]] = 1;
      fwrite(is_b, sizeof(int32_t), templ->n_points, f);
      fwrite(fit->points, sizeof(double), 3 * templ->n_points, f); /* boundary targets = our boundary */
      for (int c = 0; c < 4; ++c) {
        int32_t np = (int32_t)t->surfaces[c]->n_points;
        fwrite(&np, sizeof np, 1, f);
        fwrite(t->surfaces[c]->points, sizeof(double), 3 * (size_t)np, f);
      }
      write_leaflet_columns(f, templ);
      fclose(f);
      free(is_b);
      char cmd[4096];
      snprintf(cmd, sizeof cmd, "/usr/bin/python3 '%s' '%s/peer_input.bin' '%s/peer_output.bin' > '%s/peer.json'", peer,
               out_dir, out_dir, out_dir);
      int rc = system(cmd);
      snprintf(path, sizeof path, "%s/peer_output.bin", out_dir);
      f = rc == 0 ? fopen(path, "rb") : NULL;
      if (f) {
        double* px = malloc(3 * templ->n_points * sizeof(double));
        size_t got = fread(px, sizeof(double), 3 * templ->n_points, f);
        fclose(f);
        if (got == 3 * templ->n_points) {
          Metrics pm = measure(ctx, templ, px, t, t->landmarks);
          snprintf(path, sizeof path, "%s/peer_metrics.json", out_dir);
          FILE* pj = fopen(path, "w");
          fprintf(pj, "{\"ours_seconds\":%.4f,", times[i]);
          fprintf(pj, "\"ours\":{");
          print_metrics(pj, &m);
          fprintf(pj, "},\"peer\":{");
          print_metrics(pj, &pm);
          fprintf(pj, "}}\n");
          fclose(pj);
        }
        free(px);
      } else {
        fprintf(stderr, "peer failed (rc %d)\n", rc);
      }
    }
    avm_quadmesh_destroy(fit);
    avm_fit_targets_destroy(t);
  }
  fprintf(js, "],\n\"median_fit_seconds_100k\":%.4f,\n\"scaling\":[\n", timed ? median(times, timed) : 0.0);
  const size_t sizes[] = {10000, 30000, 100000, 300000, 1000000};
  for (int k = 0; k < (only ? 0 : 5); ++k) {
    FitTargetSpec sp = case_spec(100 + k, sizes[k], 0.25);
    AvmFitTargets* t = ftt_make(ctx, &sp);
    size_t tris = 0;
    for (int c = 0; c < 4; ++c) tris += t->surfaces[c]->n_triangles;
    AvmQuadMesh* fit = NULL;
    double t0 = now();
    AvmStatus st = avm_fit_run(ctx, templ, t, NULL, NULL, NULL, &fit);
    double el = now() - t0;
    fprintf(js, "%s{\"triangles\":%zu,\"status\":\"%s\",\"fit_seconds\":%.4f}\n", k ? "," : "", tris, avm_status_name(st), el);
    fprintf(stderr, "scaling %zu triangles: %.3f s\n", tris, el);
    avm_quadmesh_destroy(fit);
    avm_fit_targets_destroy(t);
  }
  fprintf(js, "]}\n");
  fclose(js);
  free(times);
  avm_quadmesh_destroy(templ);
  avm_context_destroy(ctx);
  return 0;
}
