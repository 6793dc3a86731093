/* Synthetic cohort: split sizes, parameter ranges, case folder layout, irregular surfaces,
 * curves on their surfaces and landmarks on their curves, CT values at known places, and
 * byte-identical output for the same seed. */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "avm/avm_io.h"
#include "avm/avm_markups.h"
#include "avm/avm_synth.h"
#include "avm_test.h"
#include "test_files.h"
#include "avm_vec3.h"


static char g_dir[] = "/tmp/avm_test_synth_XXXXXX";

/* ------------------------------------------------------------ helpers */

static void path_join(char* out, size_t cap, const char* a, const char* b) {
  size_t na = strlen(a), nb = strlen(b);
  if (na + nb + 2 > cap) {
    out[0] = '\0';
    return;
  }
  memcpy(out, a, na);
  out[na] = '/';
  memcpy(out + na + 1, b, nb + 1);
}

static int files_identical(const char* a, const char* b) {
  size_t na = 0, nb = 0;
  char *da = avm_test_read_file(a, &na), *db = avm_test_read_file(b, &nb);
  int same = da && db && na == nb && memcmp(da, db, na) == 0;
  free(da);
  free(db);
  return same;
}

static double seg_dist(const double p[3], const double a[3], const double b[3]) {
  double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  double l2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
  double f = l2 > 0 ? (ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / l2 : 0;
  f = f < 0 ? 0 : (f > 1 ? 1 : f);
  double q[3] = {a[0] + f * ab[0], a[1] + f * ab[1], a[2] + f * ab[2]};
  return avm_dist3(p, q);
}

/* Distance from p to triangle abc: inside the prism the plane distance, else the nearest edge. */
static double tri_dist(const double p[3], const double a[3], const double b[3], const double c[3]) {
  double e0[3], e1[3], n[3], ap[3];
  for (int i = 0; i < 3; ++i) {
    e0[i] = b[i] - a[i];
    e1[i] = c[i] - a[i];
    ap[i] = p[i] - a[i];
  }
  n[0] = e0[1] * e1[2] - e0[2] * e1[1];
  n[1] = e0[2] * e1[0] - e0[0] * e1[2];
  n[2] = e0[0] * e1[1] - e0[1] * e1[0];
  double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (len > 0) {
    double d = (ap[0] * n[0] + ap[1] * n[1] + ap[2] * n[2]) / len;
    double q[3] = {p[0] - d * n[0] / len, p[1] - d * n[1] / len, p[2] - d * n[2] / len};
    const double* v[3] = {a, b, c};
    int inside = 1;
    for (int k = 0; k < 3 && inside; ++k) {
      const double *s = v[k], *t = v[(k + 1) % 3];
      double et[3] = {t[0] - s[0], t[1] - s[1], t[2] - s[2]}, sq[3] = {q[0] - s[0], q[1] - s[1], q[2] - s[2]}, cr[3];
      cr[0] = et[1] * sq[2] - et[2] * sq[1];
      cr[1] = et[2] * sq[0] - et[0] * sq[2];
      cr[2] = et[0] * sq[1] - et[1] * sq[0];
      if (cr[0] * n[0] + cr[1] * n[1] + cr[2] * n[2] < 0) inside = 0;
    }
    if (inside) return fabs(d);
  }
  return fmin(seg_dist(p, a, b), fmin(seg_dist(p, b, c), seg_dist(p, a, c)));
}

/* Distance from p to the surface; *edge receives the longest edge of the nearest triangle (the
 * facets cut corners by a fraction of it where the shape bends or has a ridge). */
static double surface_distance(const AvmSurface* s, const double p[3], double* edge) {
  const double* x = avm_surface_points(s);
  const int32_t* t = avm_surface_triangles(s);
  double best = INFINITY;
  *edge = 0;
  for (size_t i = 0; i < avm_surface_triangle_count(s); ++i) {
    const double *a = x + 3 * t[3 * i], *b = x + 3 * t[3 * i + 1], *c = x + 3 * t[3 * i + 2];
    /* cheap reject by the distance to a vertex minus the triangle's size */
    double r = fmax(avm_dist3(a, b), avm_dist3(a, c));
    if (avm_dist3(p, a) - r > best) continue;
    double d = tri_dist(p, a, b, c);
    if (d < best) {
      best = d;
      *edge = fmax(r, avm_dist3(b, c));
    }
  }
  return best;
}

/* Longest distance between neighbouring points of a polyline. */
static double longest_segment(const AvmPolyline* l) {
  const double* x = avm_polyline_points(l);
  size_t n = avm_polyline_point_count(l);
  double longest = 0;
  for (size_t i = 0; i + 1 < n; ++i) longest = fmax(longest, avm_dist3(x + 3 * i, x + 3 * i + 3));
  return longest;
}

/* Distance to the uniform Catmull-Rom spline through the polyline's points (how Slicer draws a
 * curve), sampled 32 times per segment; the chords alone cut corners at sparse clicks. */
static double spline_distance(const AvmPolyline* l, const double p[3]) {
  const double* x = avm_polyline_points(l);
  long n = (long)avm_polyline_point_count(l);
  int closed = avm_polyline_is_closed(l);
  double best = INFINITY, prev[3] = {0, 0, 0};
  long segments = closed ? n : n - 1;
  for (long i = 0; i < segments; ++i) {
    const double* q[4];
    for (int k = -1; k <= 2; ++k) {
      long j = i + k;
      j = closed ? ((j % n) + n) % n : (j < 0 ? 0 : (j >= n ? n - 1 : j));
      q[k + 1] = x + 3 * j;
    }
    for (int step = 0; step <= 32; ++step) {
      double t = step / 32.0, t2 = t * t, t3 = t2 * t, cur[3];
      for (int d = 0; d < 3; ++d)
        cur[d] = 0.5 * (2 * q[1][d] + (-q[0][d] + q[2][d]) * t + (2 * q[0][d] - 5 * q[1][d] + 4 * q[2][d] - q[3][d]) * t2 +
                        (-q[0][d] + 3 * q[1][d] - 3 * q[2][d] + q[3][d]) * t3);
      if (step > 0 || i > 0) best = fmin(best, seg_dist(p, prev, cur));
      memcpy(prev, cur, sizeof prev);
    }
  }
  return best;
}

static const cJSON* jget(const cJSON* o, const char* key) { return cJSON_GetObjectItemCaseSensitive(o, key); }
static double jnum(const cJSON* o, const char* key) { return jget(o, key) ? jget(o, key)->valuedouble : NAN; }
static void jvec(const cJSON* arr, double* out, int n) {
  for (int i = 0; i < n; ++i) out[i] = cJSON_GetArrayItem(arr, i) ? cJSON_GetArrayItem(arr, i)->valuedouble : NAN;
}

static cJSON* read_json(const char* path) {
  char* text = avm_test_read_file(path, NULL);
  cJSON* root = text ? cJSON_Parse(text) : NULL;
  free(text);
  return root;
}

/* ------------------------------------------------------------ splits */

static void test_split_counts(void) {
  int a, b, c;
  avm_synth_split_counts(172, &a, &b, &c);
  AVM_CHECK(a == 121 && b == 19 && c == 32);
  for (int n = 1; n <= 400; ++n) {
    avm_synth_split_counts(n, &a, &b, &c);
    AVM_CHECK_MSG(a + b + c == n && a >= 0 && b >= 0 && c >= 0, "n=%d: %d %d %d", n, a, b, c);
    AVM_CHECK_MSG(abs(a - (int)floor(n * 121.0 / 172 + 0.5)) == 0, "n=%d train %d", n, a);
  }
  avm_synth_split_counts(10, &a, &b, &c);
  AVM_CHECK(a == 7 && b == 1 && c == 2);

  AvmContext* ctx = avm_context_create();
  int split[172], again[172], counts[3] = {0, 0, 0};
  AVM_CHECK_STATUS(avm_synth_assign_splits(ctx, 7, 172, split), AVM_OK);
  AVM_CHECK_STATUS(avm_synth_assign_splits(ctx, 7, 172, again), AVM_OK);
  for (int i = 0; i < 172; ++i) {
    AVM_CHECK(split[i] >= 0 && split[i] <= 2);
    counts[split[i]]++;
  }
  AVM_CHECK(counts[0] == 121 && counts[1] == 19 && counts[2] == 32);
  AVM_CHECK(memcmp(split, again, sizeof split) == 0);
  /* shuffled: not simply the first 121 cases in train */
  int first_block_train = 0;
  for (int i = 0; i < 121; ++i) first_block_train += split[i] == 0;
  AVM_CHECK(first_block_train < 121);
  AVM_CHECK(strcmp(avm_synth_split_name(1), "val") == 0 && avm_synth_split_name(3) == NULL);
  avm_context_destroy(ctx);
}

/* ------------------------------------------------------------ parameter ranges */

static int in(double v, double lo, double hi) { return v >= lo - 1e-12 && v <= hi + 1e-12; }

static void test_parameter_ranges(void) {
  AvmContext* ctx = avm_context_create();
  int n = 200, males = 0, closed = 0, calcified = 0, noise_seen[4] = {0};
  for (int i = 0; i < n; ++i) {
    AvmSynthCase c;
    avm_synth_sample_case(1234, i, &c);
    AvmSynthCase again;
    avm_synth_sample_case(1234, i, &again);
    AVM_CHECK(memcmp(&c, &again, sizeof c) == 0);
    const AvmValveShape* s = &c.shape;
    AVM_CHECK_STATUS(avm_valve_shape_validate(ctx, s), AVM_OK);
    males += c.male;
    if (c.male) {
      AVM_CHECK_MSG(in(c.annulus_diameter_mm, 19.0, 29.8), "annulus %g", c.annulus_diameter_mm);
      AVM_CHECK(in(c.sinus_diameter_mm, 24.7, 40.1) && in(c.stj_diameter_mm, 17.6, 32.4));
    } else {
      AVM_CHECK_MSG(in(c.annulus_diameter_mm, 17.4, 24.6), "annulus %g", c.annulus_diameter_mm);
      AVM_CHECK(in(c.sinus_diameter_mm, 21.8, 33.4) && in(c.stj_diameter_mm, 16.4, 27.2));
    }
    AVM_CHECK(c.sinus_diameter_mm >= fmax(c.annulus_diameter_mm, c.stj_diameter_mm) + 3.0 - 1e-9);
    AVM_CHECK(in(s->commissure_height, 13, 19) && in(s->crown_exponent, 1.2, 1.8));
    for (int k = 0; k < 3; ++k) {
      double a, b;
      AVM_CHECK(in(s->hinge_offset[k], -1.5, 1.5));
      avm_valve_sinus_span(s, k, &a, &b);
      AVM_CHECK_MSG(in((b - a) * AVM_DEG, 108, 132), "sinus span %g", (b - a) * AVM_DEG);
    }
    AVM_CHECK(in(s->opening, 0, 0.15) || in(s->opening, 0.6, 1.0));
    closed += s->opening <= 0.15;
    AVM_CHECK(in(s->coaptation_depth, 2, 5) && in(s->belly_sag, 1.5, 4));
    AVM_CHECK(in(s->leaflet_thickness, 0.3, 0.5) && in(s->wall_thickness, 1.5, 2.2));
    AVM_CHECK(in(s->lvot_length, 4, 7) && in(s->aorta_length, 4, 7));
    /* pose: the valve axis (third rotation column) is 20..50 degrees from +z */
    double tilt = acos(c.rotation[8]) * AVM_DEG;
    AVM_CHECK_MSG(in(tilt, 20, 50), "tilt %g", tilt);
    double det = c.rotation[0] * (c.rotation[4] * c.rotation[8] - c.rotation[5] * c.rotation[7]) -
                 c.rotation[1] * (c.rotation[3] * c.rotation[8] - c.rotation[5] * c.rotation[6]) +
                 c.rotation[2] * (c.rotation[3] * c.rotation[7] - c.rotation[4] * c.rotation[6]);
    AVM_CHECK_NEAR(det, 1.0, 1e-9);
    /* CT grid and the valve centre at least 25 mm inside every face */
    AVM_CHECK(in(c.ct_spacing[0], 0.5, 0.8) && c.ct_spacing[1] == c.ct_spacing[0] && in(c.ct_spacing[2], 0.6, 1.0));
    double centre_v[3] = {0, 0, 0.5 * (s->commissure_height + s->aorta_length - s->lvot_length)}, centre[3];
    avm_synth_valve_to_lps(&c, centre_v, centre);
    for (int d = 0; d < 3; ++d) {
      double lo = c.ct_origin[d], hi = lo + (c.ct_dims[d] - 1) * c.ct_spacing[d];
      AVM_CHECK(in(hi - lo, d < 2 ? 98 : 88, d < 2 ? 101 : 91));
      AVM_CHECK_MSG(centre[d] - lo >= 25 && hi - centre[d] >= 25, "centre %g in %g..%g", centre[d], lo, hi);
    }
    double back[3];
    avm_synth_lps_to_valve(&c, centre, back);
    AVM_CHECK(avm_dist3(back, centre_v) < 1e-9);
    AVM_CHECK(in(c.hu_blood, 300, 350) && in(c.hu_wall, 60, 110) && in(c.hu_leaflet, 60, 110));
    AVM_CHECK(in(c.hu_myocardium, 79, 104) && in(c.hu_fat, -100, -50) && in(c.blur_sigma_mm, 0.4, 0.8));
    int level = c.noise_sd_hu == 11 ? 0 : c.noise_sd_hu == 18 ? 1 : c.noise_sd_hu == 37.5 ? 2 : c.noise_sd_hu == 80 ? 3 : -1;
    AVM_CHECK(level >= 0);
    if (level >= 0) noise_seen[level]++;
    AVM_CHECK(c.calcium_count >= 0 && c.calcium_count <= 3);
    calcified += c.calcium_count > 0;
    for (int k = 0; k < c.calcium_count; ++k)
      AVM_CHECK(in(c.calcium[k].radius_mm, 0.8, 2.5) && in(c.calcium[k].hu, 400, 1200) && c.calcium[k].leaflet >= 0 &&
                c.calcium[k].leaflet <= 2);
    for (int k = 0; k < 4; ++k) AVM_CHECK(in(c.density_factor[k], 3, 5));
    AvmSynthMeasures m;
    avm_synth_measures(&c, &m);
    AVM_CHECK_NEAR(m.annulus_diameter_mm, c.annulus_diameter_mm, 1e-9);
    AVM_CHECK_NEAR(m.stj_diameter_mm, c.stj_diameter_mm, 1e-6);
    AVM_CHECK(m.sinus_diameter_mm >= c.sinus_diameter_mm - 1e-6 && m.sinus_diameter_mm < c.sinus_diameter_mm + 1.0);
    AVM_CHECK(in(m.mean_commissure_height_mm, 11, 21));
    for (int k = 0; k < 3; ++k) AVM_CHECK_MSG(in(m.geometric_height_mm[k], 10, 30), "geometric height %g", m.geometric_height_mm[k]);
  }
  AVM_CHECK_MSG(males > 70 && males < 130, "males %d of %d", males, n);
  AVM_CHECK_MSG(closed > 95 && closed < 145, "closed %d of %d", closed, n);
  AVM_CHECK_MSG(calcified > 35 && calcified < 85, "calcified %d of %d", calcified, n);
  for (int k = 0; k < 4; ++k) AVM_CHECK(noise_seen[k] > 20);
  avm_context_destroy(ctx);
}

/* ------------------------------------------------------------ surfaces */

typedef struct EdgeKey {
  int32_t a, b;
} EdgeKey;

static int edge_cmp(const void* x, const void* y) {
  const EdgeKey *p = (const EdgeKey*)x, *q = (const EdgeKey*)y;
  if (p->a != q->a) return p->a < q->a ? -1 : 1;
  return p->b < q->b ? -1 : (p->b > q->b);
}

/* Manifold, consistently oriented, the expected Euler characteristic, and irregular. */
static void check_surface(const AvmSurface* s, const char* name, int euler_expected) {
  size_t nt = avm_surface_triangle_count(s), np = avm_surface_point_count(s);
  const int32_t* t = avm_surface_triangles(s);
  const double* x = avm_surface_points(s);
  EdgeKey* directed = (EdgeKey*)malloc(sizeof(EdgeKey) * 3 * nt);
  EdgeKey* undirected = (EdgeKey*)malloc(sizeof(EdgeKey) * 3 * nt);
  double sum = 0, sum2 = 0;
  double* areas = (double*)malloc(sizeof(double) * nt);
  int* valence = (int*)calloc(np, sizeof(int));
  for (size_t i = 0; i < nt; ++i) {
    for (int k = 0; k < 3; ++k) {
      int32_t a = t[3 * i + k], b = t[3 * i + (k + 1) % 3];
      directed[3 * i + k] = (EdgeKey){a, b};
      undirected[3 * i + k] = (EdgeKey){a < b ? a : b, a < b ? b : a};
    }
    const double *p = x + 3 * t[3 * i], *q = x + 3 * t[3 * i + 1], *r = x + 3 * t[3 * i + 2];
    double u[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]}, v[3] = {r[0] - p[0], r[1] - p[1], r[2] - p[2]};
    double c[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    areas[i] = 0.5 * sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    sum += areas[i];
    sum2 += areas[i] * areas[i];
  }
  qsort(directed, 3 * nt, sizeof(EdgeKey), edge_cmp);
  qsort(undirected, 3 * nt, sizeof(EdgeKey), edge_cmp);
  int duplicate_directed = 0, over_shared = 0;
  for (size_t i = 1; i < 3 * nt; ++i) duplicate_directed += edge_cmp(&directed[i], &directed[i - 1]) == 0;
  size_t edges = 0, boundary = 0;
  for (size_t i = 0; i < 3 * nt;) {
    size_t j = i;
    while (j < 3 * nt && edge_cmp(&undirected[j], &undirected[i]) == 0) ++j;
    ++edges;
    if (j - i == 1) boundary++;
    if (j - i > 2) over_shared++;
    valence[undirected[i].a]++;
    valence[undirected[i].b]++;
    i = j;
  }
  long euler = (long)np - (long)edges + (long)nt;
  AVM_CHECK_MSG(duplicate_directed == 0, "%s: %d edges used twice in the same direction (orientation)", name, duplicate_directed);
  AVM_CHECK_MSG(over_shared == 0, "%s: %d non-manifold edges", name, over_shared);
  AVM_CHECK_MSG(euler == euler_expected, "%s: Euler characteristic %ld, expected %d", name, euler, euler_expected);
  double mean = sum / nt, cv = sqrt(fmax(0, sum2 / nt - mean * mean)) / mean;
  AVM_CHECK_MSG(cv > 0.3, "%s: triangle area CV %.3f (too regular)", name, cv);
  double vsum = 0, vsum2 = 0;
  for (size_t i = 0; i < np; ++i) {
    vsum += valence[i];
    vsum2 += (double)valence[i] * valence[i];
  }
  double vsd = sqrt(fmax(0, vsum2 / np - (vsum / np) * (vsum / np)));
  AVM_CHECK_MSG(vsd > 0.6, "%s: valence SD %.3f (template-like)", name, vsd);
  printf("%s: %zu points, %zu triangles, %zu boundary edges, area CV %.2f, valence SD %.2f\n", name, np, nt, boundary, cv, vsd);
  free(directed);
  free(undirected);
  free(areas);
  free(valence);
}

/* ------------------------------------------------------------ cohort on disk */

static const char* const kCaseFiles[] = {
    "wall.vtp", "leaflet0.vtp", "leaflet1.vtp", "leaflet2.vtp", "leaflet0_attachment.mrk.json", "leaflet0_free_edge.mrk.json",
    "leaflet1_attachment.mrk.json", "leaflet1_free_edge.mrk.json", "leaflet2_attachment.mrk.json",
    "leaflet2_free_edge.mrk.json", "wall_inflow.mrk.json", "wall_outflow.mrk.json", "landmarks.mrk.json", "truth.json", NULL};

/* The regular files directly in dir (0 when it cannot be opened). */
static int count_regular_files(const char* dir) {
  DIR* d = opendir(dir);
  int m = 0;
  if (!d) return 0;
  struct dirent* e;
  while ((e = readdir(d)))
    if (e->d_name[0] != '.') {
      char p[4096];
      struct stat sb;
      path_join(p, sizeof p, dir, e->d_name);
      if (stat(p, &sb) == 0 && S_ISREG(sb.st_mode)) ++m;
    }
  closedir(d);
  return m;
}

/* Every regular file of dir a has a byte-identical twin in b, and the counts match. */
static int compare_dirs(const char* a, const char* b, int* files) {
  DIR* d = opendir(a);
  if (!d) return 0;
  int ok = 1, n = 0;
  struct dirent* e;
  while ((e = readdir(d))) {
    if (e->d_name[0] == '.') continue;
    char pa[4096], pb[4096];
    path_join(pa, sizeof pa, a, e->d_name);
    path_join(pb, sizeof pb, b, e->d_name);
    struct stat sb;
    if (stat(pa, &sb) != 0) continue;
    if (S_ISDIR(sb.st_mode)) {
      int sub = 0;
      ok = compare_dirs(pa, pb, &sub) && ok;
      n += sub;
      continue;
    }
    ++n;
    if (!files_identical(pa, pb)) {
      fprintf(stderr, "differs: %s %s\n", pa, pb);
      ok = 0;
    }
  }
  closedir(d);
  if (count_regular_files(a) != count_regular_files(b)) ok = 0;
  if (files) *files = n;
  return ok;
}

static int count_stages = 0;
static int cancel_at = -1;
static int on_progress(void* user, int case_index, int case_count, const char* stage) {
  (void)user;
  (void)case_index;
  (void)case_count;
  (void)stage;
  return ++count_stages == cancel_at;
}

/* Curve points must lie within tol + 0.3 x the local edge length of their surface (facets cut
 * the annulus and STJ ridges and the closed free edge's centre); landmarks within landmark_tol
 * + 0.15 x the curve's longest click spacing of the spline through the clicks. */
static void check_case_curves_and_landmarks(const char* case_dir, double sigma) {
  /* 3 SD of the noise plus the clicks' 0.1 mm jitter; a commissure landmark and the two
   * attachment ends it joins carry three independent jitters and two leaflets' noise. */
  double tol = 3 * sigma + 0.1, landmark_tol = 3 * sigma + 0.4, end_tol = 0.6 + 6 * sigma;
  char path[4096];
  AvmContext* ctx = avm_context_create();
  AvmSurface* surf[4] = {NULL};
  const char* names[4] = {"wall.vtp", "leaflet0.vtp", "leaflet1.vtp", "leaflet2.vtp"};
  for (int k = 0; k < 4; ++k) {
    path_join(path, sizeof path, case_dir, names[k]);
    AVM_CHECK_STATUS(avm_surface_read(ctx, path, &surf[k]), AVM_OK);
  }
  if (!surf[0] || !surf[1] || !surf[2] || !surf[3]) goto done;
  check_surface(surf[0], "wall", 0);
  for (int k = 1; k < 4; ++k) check_surface(surf[k], names[k], 1);
  AvmPolyline* curves[8] = {NULL};
  double worst_all = 0, worst_landmark = 0;
  for (int i = 0; i < 8; ++i) {
    char name[64];
    snprintf(name, sizeof name, "%s.mrk.json", avm_synth_curve_name(i));
    path_join(path, sizeof path, case_dir, name);
    AVM_CHECK_STATUS(avm_markups_read_curve(ctx, path, &curves[i]), AVM_OK);
    if (!curves[i]) continue;
    size_t n = avm_polyline_point_count(curves[i]);
    AVM_CHECK(n >= 12 && n <= 60);
    AVM_CHECK(avm_polyline_is_closed(curves[i]) == (i >= 6));
    const AvmSurface* on = i < 6 ? surf[1 + i / 2] : surf[0];
    for (size_t j = 0; j < n; ++j) {
      double edge, d = surface_distance(on, avm_polyline_points(curves[i]) + 3 * j, &edge);
      AVM_CHECK_MSG(d <= tol + 0.3 * edge, "%s: point %zu %.3f mm off its surface (tolerance %.3f + 0.3 x %.2f)",
                    avm_synth_curve_name(i), j, d, tol, edge);
      worst_all = fmax(worst_all, d);
      if (i < 6 && i % 2 == 0) { /* attachment lines also lie on the wall (its own noise too) */
        double wall_edge, dw = surface_distance(surf[0], avm_polyline_points(curves[i]) + 3 * j, &wall_edge);
        AVM_CHECK_MSG(dw <= 2 * tol + 0.3 * fmax(edge, wall_edge), "%s: point %zu %.3f mm off the wall",
                      avm_synth_curve_name(i), j, dw);
      }
    }
  }
  AvmLandmarks* lm = NULL;
  path_join(path, sizeof path, case_dir, "landmarks.mrk.json");
  AVM_CHECK_STATUS(avm_markups_read_landmarks(ctx, path, &lm), AVM_OK);
  if (lm) {
    AVM_CHECK(avm_landmarks_count(lm) == 6);
    for (int i = 0; i < 6; ++i) {
      double p[3];
      AVM_CHECK(avm_landmarks_find(lm, avm_valve_landmark_label(i), p));
      if (i < 3 && curves[2 * i]) {
        double d = spline_distance(curves[2 * i], p), lim = landmark_tol + 0.15 * longest_segment(curves[2 * i]);
        AVM_CHECK_MSG(d <= lim, "%s: %.3f mm from leaflet%d's attachment line (tolerance %.2f)", avm_valve_landmark_label(i), d, i, lim);
        worst_landmark = fmax(worst_landmark, d);
      } else if (i >= 3) { /* commissure k,k+1: an end of both attachment lines */
        int k = i - 3;
        const AvmPolyline* lines[2] = {curves[2 * k], curves[2 * ((k + 1) % 3)]};
        for (int l = 0; l < 2; ++l) {
          if (!lines[l]) continue;
          const double* x = avm_polyline_points(lines[l]);
          size_t n = avm_polyline_point_count(lines[l]);
          double d = fmin(avm_dist3(p, x), avm_dist3(p, x + 3 * (n - 1)));
          AVM_CHECK_MSG(d <= end_tol, "%s: %.3f mm from an end of attachment line %d", avm_valve_landmark_label(i), d, l);
          worst_landmark = fmax(worst_landmark, d);
        }
      }
    }
    avm_landmarks_destroy(lm);
  }
  printf("%s: curve points at most %.3f mm off their surfaces (tolerance %.2f + 0.3 x local edge), landmarks at most %.3f mm "
         "off their curves (tolerance %.2f + 0.15 x click spacing)\n", case_dir, worst_all, tol, worst_landmark, landmark_tol);
  for (int i = 0; i < 8; ++i) avm_polyline_destroy(curves[i]);
done:
  for (int k = 0; k < 4; ++k) avm_surface_destroy(surf[k]);
  avm_context_destroy(ctx);
}

/* Mean of the 3x3x3 voxels around the voxel nearest to an LPS point; -1e9 when outside. */
static double mean_around(const AvmVolume* v, const double lps[3]) {
  double ijk[3];
  int32_t dims[3];
  avm_volume_lps_to_index(v, lps, ijk);
  avm_volume_dims(v, dims);
  int c[3] = {(int)floor(ijk[0] + 0.5), (int)floor(ijk[1] + 0.5), (int)floor(ijk[2] + 0.5)};
  for (int d = 0; d < 3; ++d)
    if (c[d] < 1 || c[d] >= dims[d] - 1) return -1e9;
  const float* x = avm_volume_voxels_const(v);
  double sum = 0;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        sum += x[(size_t)(c[0] + dx) + (size_t)dims[0] * ((size_t)(c[1] + dy) + (size_t)dims[1] * (size_t)(c[2] + dz))];
  return sum / 27.0;
}

static double value_at(const AvmVolume* v, const double lps[3]) {
  double ijk[3];
  int32_t dims[3];
  avm_volume_lps_to_index(v, lps, ijk);
  avm_volume_dims(v, dims);
  int c[3] = {(int)floor(ijk[0] + 0.5), (int)floor(ijk[1] + 0.5), (int)floor(ijk[2] + 0.5)};
  for (int d = 0; d < 3; ++d)
    if (c[d] < 0 || c[d] >= dims[d]) return -1e9;
  return avm_volume_voxels_const(v)[(size_t)c[0] + (size_t)dims[0] * ((size_t)c[1] + (size_t)dims[1] * (size_t)c[2])];
}

/* Valve frame -> LPS with the pose read back from truth.json. */
static void truth_to_lps(const cJSON* truth, const double v[3], double out[3]) {
  const cJSON* pose = jget(truth, "pose");
  double r[9], t[3];
  for (int i = 0; i < 3; ++i) jvec(cJSON_GetArrayItem(jget(pose, "rotation"), i), r + 3 * i, 3);
  jvec(jget(pose, "translation_mm"), t, 3);
  for (int i = 0; i < 3; ++i) out[i] = r[3 * i] * v[0] + r[3 * i + 1] * v[1] + r[3 * i + 2] * v[2] + t[i];
}

static void check_ct(const char* case_dir) {
  char path[4096];
  AvmContext* ctx = avm_context_create();
  path_join(path, sizeof path, case_dir, "truth.json");
  cJSON* truth = read_json(path);
  AVM_CHECK(truth != NULL);
  AvmVolume *ct = NULL, *labels = NULL;
  path_join(path, sizeof path, case_dir, "ct.nii.gz");
  AVM_CHECK_STATUS(avm_volume_read(ctx, path, &ct), AVM_OK);
  path_join(path, sizeof path, case_dir, "labels.nii.gz");
  AVM_CHECK_STATUS(avm_volume_read(ctx, path, &labels), AVM_OK);
  if (!truth || !ct || !labels) goto done;
  const cJSON* jct = jget(truth, "ct");
  const cJSON* shape = jget(truth, "valve_shape");
  double spacing[3], origin[3], sp_read[3], or_read[3];
  int32_t dims_read[3];
  jvec(jget(jct, "spacing_mm"), spacing, 3);
  jvec(jget(jct, "origin_lps_mm"), origin, 3);
  avm_volume_spacing(ct, sp_read);
  avm_volume_origin(ct, or_read);
  avm_volume_dims(ct, dims_read);
  for (int d = 0; d < 3; ++d) {
    AVM_CHECK_NEAR(sp_read[d], spacing[d], 1e-6);
    AVM_CHECK_NEAR(or_read[d], origin[d], 1e-4);
    AVM_CHECK(dims_read[d] == cJSON_GetArrayItem(jget(jct, "dims"), d)->valueint);
  }
  double blood = jnum(jget(jct, "hu"), "blood"), fat = jnum(jget(jct, "hu"), "fat"), sd = jnum(jct, "noise_sd_hu");
  double hc = jnum(shape, "commissure_height_mm"), aorta = jnum(shape, "aorta_length_mm"), stj = jnum(shape, "stj_radius_mm");
  double wall = jnum(shape, "wall_thickness_mm");
  double tol = 4.0 * sd / sqrt(27.0) + 5.0; /* int16 rounding and the blur's tails add a few HU */
  /* On the axis in the ascending aorta above the commissures: blood. */
  double v_lumen[3] = {0, 0, hc + 0.5 * aorta}, lumen[3];
  truth_to_lps(truth, v_lumen, lumen);
  AVM_CHECK_MSG(fabs(mean_around(ct, lumen) - blood) <= tol, "lumen %.1f HU, blood %.1f", mean_around(ct, lumen), blood);
  AVM_CHECK(value_at(labels, lumen) == 5);
  /* Just outside the aortic wall at the same height: fat. */
  double v_out[3] = {stj + wall + 4.0, 0, hc + 0.5 * aorta}, out[3];
  truth_to_lps(truth, v_out, out);
  AVM_CHECK_MSG(fabs(mean_around(ct, out) - fat) <= tol, "outside %.1f HU, fat %.1f", mean_around(ct, out), fat);
  AVM_CHECK(value_at(labels, out) == 0);
  /* Inside the wall shell: wall label. */
  double v_wall[3] = {stj + 0.5 * wall, 0, hc + 0.5 * aorta}, pw[3];
  truth_to_lps(truth, v_wall, pw);
  AVM_CHECK(value_at(labels, pw) == 1);
  /* Every label value occurs, calcium only when there are nodules. */
  int32_t dims[3];
  avm_volume_dims(labels, dims);
  size_t n = (size_t)dims[0] * dims[1] * dims[2], counts[8] = {0};
  const float* lab = avm_volume_voxels_const(labels);
  int bad = 0;
  for (size_t i = 0; i < n; ++i) {
    int l = (int)lab[i];
    if (l < 0 || l > 7 || lab[i] != l) bad++;
    else counts[l]++;
  }
  AVM_CHECK(bad == 0);
  for (int l = 0; l < 8; ++l)
    if (l != 6) AVM_CHECK_MSG(counts[l] > 100, "label %d has %zu voxels", l, counts[l]);
  AVM_CHECK((counts[6] > 0) == (cJSON_GetArraySize(jget(jct, "calcium")) > 0));
done:
  cJSON_Delete(truth);
  avm_volume_destroy(ct);
  avm_volume_destroy(labels);
  avm_context_destroy(ctx);
}

static void test_cohort_files(void) {
  AvmContext* ctx = avm_context_create();
  AvmSynthOptions o;
  avm_synth_options_default(&o);
  AVM_CHECK(o.seed == 1 && o.count == 172 && o.surface_noise_mm == 0.2 && o.target_triangles == 100000 && o.write_ct == 1);
  o.seed = 99;
  o.count = 3;
  o.target_triangles = 12000;
  o.write_ct = 0;
  char a[4096], b[4096], p[4096];
  path_join(a, sizeof a, g_dir, "a");
  path_join(b, sizeof b, g_dir, "b");
  count_stages = 0;
  AVM_CHECK_STATUS(avm_synth_cohort(ctx, &o, a, on_progress, NULL), AVM_OK);
  AVM_CHECK_MSG(count_stages == 3 * 5 + 1, "%d progress calls", count_stages);
  AVM_CHECK_STATUS(avm_synth_cohort(ctx, &o, b, NULL, NULL), AVM_OK);
  for (int i = 0; i < 3; ++i) {
    char name[32], dir[4096];
    avm_synth_case_name(i, name, sizeof name);
    path_join(dir, sizeof dir, a, name);
    for (const char* const* f = kCaseFiles; *f; ++f) {
      path_join(p, sizeof p, dir, *f);
      AVM_CHECK_MSG(avm_test_file_exists(p), "missing %s", p);
    }
    path_join(p, sizeof p, dir, "ct.nii.gz");
    AVM_CHECK(!avm_test_file_exists(p));
  }
  path_join(p, sizeof p, a, "manifest.csv");
  char* manifest = avm_test_read_file(p, NULL);
  AVM_CHECK(manifest && strncmp(manifest, "case,split,dir\ncase_0000,", 25) == 0);
  free(manifest);
  path_join(p, sizeof p, a, "cohort.json");
  cJSON* cohort = read_json(p);
  AVM_CHECK(cohort && jnum(cohort, "seed") == 99 && jnum(cohort, "count") == 3);
  if (cohort) {
    const cJSON* splits = jget(cohort, "splits");
    int total = cJSON_GetArraySize(jget(splits, "train")) + cJSON_GetArraySize(jget(splits, "val")) +
                cJSON_GetArraySize(jget(splits, "test"));
    AVM_CHECK(total == 3 && cJSON_GetArraySize(jget(splits, "train")) == 2);
  }
  cJSON_Delete(cohort);
  int files = 0;
  AVM_CHECK_MSG(compare_dirs(a, b, &files), "two runs with the same seed differ");
  AVM_CHECK(files == 3 * 14 + 2);

  /* Case 1 alone gives the same files as within the cohort. */
  char single[4096], case1[4096];
  path_join(single, sizeof single, g_dir, "single");
  path_join(case1, sizeof case1, a, "case_0001");
  cJSON* t1 = NULL;
  path_join(p, sizeof p, case1, "truth.json");
  t1 = read_json(p);
  const char* split1 = t1 && jget(t1, "split") ? jget(t1, "split")->valuestring : "train";
  AVM_CHECK_STATUS(avm_synth_write_case(ctx, &o, 1, split1, single, NULL, NULL), AVM_OK);
  AVM_CHECK(compare_dirs(case1, single, NULL));
  cJSON_Delete(t1);

  /* truth.json: the derived measures and the triangle counts match the surfaces. */
  path_join(p, sizeof p, case1, "truth.json");
  cJSON* truth = read_json(p);
  AVM_CHECK(truth != NULL);
  if (truth) {
    AVM_CHECK(jnum(truth, "case_index") == 1 && jnum(truth, "seed") == 99);
    const cJSON* m = jget(truth, "measures");
    AVM_CHECK(cJSON_GetArraySize(jget(m, "geometric_height_mm")) == 3 && jnum(m, "annulus_diameter_mm") > 15);
    AvmSurface* wall = NULL;
    path_join(p, sizeof p, case1, "wall.vtp");
    AVM_CHECK_STATUS(avm_surface_read(ctx, p, &wall), AVM_OK);
    if (wall)
      AVM_CHECK(jnum(jget(jget(truth, "surfaces"), "triangles"), "wall") == (double)avm_surface_triangle_count(wall));
    avm_surface_destroy(wall);
    double total = 0;
    const cJSON* tri = jget(jget(truth, "surfaces"), "triangles");
    for (const cJSON* e = tri ? tri->child : NULL; e; e = e->next) total += e->valuedouble;
    AVM_CHECK_MSG(fabs(total - 12000) < 0.1 * 12000, "total triangles %g for a target of 12000", total);
    char* ct_text = cJSON_PrintUnformatted(jget(truth, "ct"));
    AVM_CHECK(ct_text && strstr(ct_text, "blood_pool") != NULL);
    cJSON_free(ct_text);
  }
  cJSON_Delete(truth);

  /* Curves on their surfaces, landmarks on their curves. */
  check_case_curves_and_landmarks(case1, 0.2);
  /* Without surface noise only the 0.1 mm tangential jitter and the facets remain. */
  char clean_dir[4096];
  path_join(clean_dir, sizeof clean_dir, g_dir, "noise_free");
  o.surface_noise_mm = 0.0;
  AVM_CHECK_STATUS(avm_synth_write_case(ctx, &o, 0, "train", clean_dir, NULL, NULL), AVM_OK);
  check_case_curves_and_landmarks(clean_dir, 0.0);
  avm_context_destroy(ctx);
}

static void test_ct_case(void) {
  AvmContext* ctx = avm_context_create();
  AvmSynthOptions o;
  avm_synth_options_default(&o);
  o.seed = 5;
  o.count = 4;
  o.target_triangles = 8000;
  char c1[4096], c2[4096];
  path_join(c1, sizeof c1, g_dir, "ct1");
  path_join(c2, sizeof c2, g_dir, "ct2");
  AVM_CHECK_STATUS(avm_synth_write_case(ctx, &o, 2, "test", c1, NULL, NULL), AVM_OK);
  AVM_CHECK_STATUS(avm_synth_write_case(ctx, &o, 2, "test", c2, NULL, NULL), AVM_OK);
  int files = 0;
  AVM_CHECK_MSG(compare_dirs(c1, c2, &files), "CT case differs between runs");
  AVM_CHECK(files == 16);
  check_ct(c1);
  avm_context_destroy(ctx);
}

static void test_failures(void) {
  AvmContext* ctx = avm_context_create();
  AvmSynthOptions o;
  avm_synth_options_default(&o);
  o.count = 0;
  AVM_CHECK_STATUS(avm_synth_options_validate(ctx, &o), AVM_ERR_INVALID_ARGUMENT);
  o.count = 2;
  o.surface_noise_mm = -1;
  AVM_CHECK_STATUS(avm_synth_cohort(ctx, &o, g_dir, NULL, NULL), AVM_ERR_INVALID_ARGUMENT);
  o.surface_noise_mm = 0.2;
  o.target_triangles = 5000;
  o.write_ct = 0;
  /* An output path below a regular file cannot be created. */
  char file[4096], below[4096];
  path_join(file, sizeof file, g_dir, "plain_file");
  FILE* f = fopen(file, "w");
  if (f) fclose(f);
  path_join(below, sizeof below, file, "cohort");
  AVM_CHECK_STATUS(avm_synth_cohort(ctx, &o, below, NULL, NULL), AVM_ERR_IO);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "plain_file");
  /* Cancelling mid-case leaves no file of that case behind. */
  char dir[4096], p[4096];
  path_join(dir, sizeof dir, g_dir, "cancelled");
  count_stages = 0;
  cancel_at = 4; /* the "ct" stage of case 0: surfaces, curves and landmarks are already written */
  AVM_CHECK_STATUS(avm_synth_cohort(ctx, &o, dir, on_progress, NULL), AVM_ERR_CANCELLED);
  cancel_at = -1;
  path_join(p, sizeof p, dir, "case_0000");
  DIR* d = opendir(p);
  int left = 0;
  struct dirent* e;
  while (d && (e = readdir(d)))
    if (e->d_name[0] != '.') ++left;
  if (d) closedir(d);
  AVM_CHECK_MSG(left == 0, "%d files left in a cancelled case", left);
  path_join(p, sizeof p, dir, "cohort.json");
  AVM_CHECK(!avm_test_file_exists(p));
  avm_context_destroy(ctx);
}

int main(void) {
  if (!mkdtemp(g_dir)) return 1;
  test_split_counts();
  test_parameter_ranges();
  test_cohort_files();
  test_ct_case();
  test_failures();
  char cmd[4200];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
  if (avm_test_failures == 0 && system(cmd) != 0) fprintf(stderr, "could not remove %s\n", g_dir);
  return AVM_TEST_EXIT_CODE();
}
