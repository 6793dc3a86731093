/* The open mid-surface of a leaflet's slab.
 *
 * The slab's boundary (an iso-surface of its blurred mask, normals outward) is closed and
 * two-sided. From every vertex a chord is cast inward along the normal until the field
 * drops below the level again; where it leaves through the opposite side (the field's
 * normal there faces the other way) the vertex is paired, and the chord's midpoint lies on
 * the slab's mid-surface whatever the chord's slant (the slab is symmetric about it). At
 * the rim (the free edge and the other borders) the chord runs along the sheet and finds
 * no opposite side, so the vertex stays unpaired. Cutting the surface's edges at unpaired
 * vertices and where the normal turns separates the two sides; one side is kept (a piece is
 * taken unless most of its midpoints repeat those of a piece already taken, i.e. it is the
 * other side of the same sheet) and its vertices are moved to their midpoints. Where two
 * leaflets touch, their labels are separate, so each gives its own sheet.
 */
#include "avm_surfaces_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_bvh.h"
#include "avm_vec3.h"

/* Two sides meet at the rim, where the normal turns half round within a few edges; along a
 * side it turns by a few degrees per edge. Edges turning more than this are cut. */
#define EDGE_NORMAL_DOT 0.9

static double sample_field(const AvmSegmentation* seg, const float* f, const double lps[3]) {
  double ijk[3];
  avm_seg_lps_to_index(seg, lps, ijk);
  const int32_t* d = seg->dims;
  double fl[3];
  long i0[3];
  for (int a = 0; a < 3; ++a) {
    if (!(ijk[a] >= 0 && ijk[a] <= d[a] - 1)) return 0.0;
    i0[a] = (long)floor(ijk[a]);
    if (i0[a] >= d[a] - 1) i0[a] = d[a] - 2 >= 0 ? d[a] - 2 : 0;
    fl[a] = ijk[a] - (double)i0[a];
  }
  double v = 0;
  for (int c = 0; c < 8; ++c) {
    long ii = i0[0] + (c & 1), jj = i0[1] + ((c >> 1) & 1), kk = i0[2] + ((c >> 2) & 1);
    if (ii >= d[0] || jj >= d[1] || kk >= d[2]) continue;
    double w = ((c & 1) ? fl[0] : 1 - fl[0]) * (((c >> 1) & 1) ? fl[1] : 1 - fl[1]) * (((c >> 2) & 1) ? fl[2] : 1 - fl[2]);
    v += w * f[(size_t)ii + (size_t)d[0] * ((size_t)jj + (size_t)d[1] * (size_t)kk)];
  }
  return v;
}

/* Outward unit normal of the field's level sets at p (minus the gradient). */
static void field_normal(const AvmSegmentation* seg, const float* f, const double p[3], double h, double n[3]) {
  for (int a = 0; a < 3; ++a) {
    double q0[3] = {p[0], p[1], p[2]}, q1[3] = {p[0], p[1], p[2]};
    q0[a] -= h;
    q1[a] += h;
    n[a] = -(sample_field(seg, f, q1) - sample_field(seg, f, q0));
  }
  avm_normalize3(n);
}

static size_t find_root(size_t* parent, size_t x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

static int cmp_double(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

typedef struct Piece {
  size_t root, size;
} Piece;

static int cmp_piece(const void* a, const void* b) {
  const Piece* x = (const Piece*)a;
  const Piece* y = (const Piece*)b;
  return (x->size < y->size) - (x->size > y->size);
}

/* Breadth-first from the taken vertices across the closed surface's edges (see the caller). */
static AvmStatus grow_side(AvmContext* ctx, const AvmTriMesh* closed, const unsigned char* paired, const Piece* pieces,
                           size_t n_pieces, size_t* parent, double half_chord, double max_reach, unsigned char* taken,
                           double* mid) {
  const size_t n = closed->n_points, nt = closed->n_triangles;
  size_t* start = (size_t*)calloc(n + 1, sizeof *start);
  int32_t* adj = (int32_t*)malloc(6 * (nt ? nt : 1) * sizeof *adj);
  double* ref = (double*)malloc(3 * (n ? n : 1) * sizeof *ref);
  double* dist = (double*)malloc((n ? n : 1) * sizeof *dist);
  size_t* queue = (size_t*)malloc((n ? n : 1) * sizeof *queue);
  unsigned char* in_piece = (unsigned char*)calloc(n ? n : 1, 1);
  size_t* fill = (size_t*)malloc((n ? n : 1) * sizeof *fill);
  AvmStatus st = AVM_OK;
  if (!start || !adj || !ref || !queue || !in_piece || !dist || !fill) {
    st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "leaflet mid-surface: out of memory");
    goto done;
  }
  for (size_t t = 0; t < nt; ++t)
    for (int e = 0; e < 3; ++e) start[closed->tri[3 * t + e] + 1] += 2;
  for (size_t v = 0; v < n; ++v) start[v + 1] += start[v];
  memcpy(fill, start, n * sizeof *fill);
  for (size_t t = 0; t < nt; ++t)
    for (int e = 0; e < 3; ++e) {
      int32_t a = closed->tri[3 * t + e], b = closed->tri[3 * t + (e + 1) % 3], c = closed->tri[3 * t + (e + 2) % 3];
      adj[fill[a]++] = b;
      adj[fill[a]++] = c;
    }
  for (size_t k = 0; k < n_pieces; ++k) in_piece[pieces[k].root] = 1;
  size_t head = 0, tail = 0;
  for (size_t v = 0; v < n; ++v)
    if (taken[v]) {
      memcpy(ref + 3 * v, closed->normal + 3 * v, 3 * sizeof(double));
      dist[v] = 0;
      queue[tail++] = v;
    }
  while (head < tail) {
    size_t v = queue[head++];
    for (size_t q = start[v]; q < start[v + 1]; ++q) {
      size_t u = (size_t)adj[q];
      if (taken[u]) continue;
      if (paired[u] && in_piece[find_root(parent, u)]) continue; /* a side of its own (kept or not) */
      const double* nu = closed->normal + 3 * u;
      if (avm_dot3(nu, ref + 3 * v) < -0.2) continue; /* past the rim's crest */
      double e[3];
      avm_sub3(closed->xyz + 3 * u, closed->xyz + 3 * v, e);
      double du = dist[v] + avm_norm3(e);
      if (du > max_reach) continue; /* the rim and holes are that narrow; the other side is farther */
      dist[u] = du;
      taken[u] = 1;
      memcpy(ref + 3 * u, ref + 3 * v, 3 * sizeof(double));
      if (!paired[u])
        for (int a = 0; a < 3; ++a) mid[3 * u + a] = closed->xyz[3 * u + a] - half_chord * nu[a];
      queue[tail++] = u;
    }
  }
done:
  free(start);
  free(adj);
  free(dist);
  free(ref);
  free(queue);
  free(in_piece);
  free(fill);
  return st;
}

AvmStatus avm_sheet_midsurface(AvmContext* ctx, const AvmSegmentation* seg, const float* field, double level,
                               const AvmTriMesh* closed, AvmTriMesh* sheet, double* thickness_mm,
                               double* paired_fraction) {
  memset(sheet, 0, sizeof *sheet);
  const size_t n = closed->n_points, nt = closed->n_triangles;
  double smin = fmin(seg->spacing[0], fmin(seg->spacing[1], seg->spacing[2]));
  double smax = fmax(seg->spacing[0], fmax(seg->spacing[1], seg->spacing[2]));
  const double step = 0.1 * smin, reach = 6.0 * smax, grad_h = 0.5 * smin;
  double* mid = (double*)malloc(3 * (n ? n : 1) * sizeof *mid);
  double* chord = (double*)malloc((n ? n : 1) * sizeof *chord);
  unsigned char* paired = (unsigned char*)calloc(n ? n : 1, 1);
  size_t* parent = (size_t*)malloc((n ? n : 1) * sizeof *parent);
  size_t* size = (size_t*)calloc(n ? n : 1, sizeof *size);
  unsigned char* taken = (unsigned char*)calloc(n ? n : 1, 1);
  int32_t* remap = (int32_t*)malloc((n ? n : 1) * sizeof *remap);
  Piece* pieces = (Piece*)malloc((n ? n : 1) * sizeof *pieces);
  double* taken_xyz = (double*)malloc(3 * (n ? n : 1) * sizeof *taken_xyz);
  AvmStatus st = AVM_OK;
  if (!mid || !chord || !paired || !parent || !size || !taken || !remap || !pieces || !taken_xyz || !closed->normal) {
    st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "leaflet mid-surface: out of memory for %zu points", n);
    goto done;
  }
  /* chords */
  size_t n_paired = 0;
  for (size_t v = 0; v < n; ++v) {
    const double* p = closed->xyz + 3 * v;
    double nv[3] = {closed->normal[3 * v], closed->normal[3 * v + 1], closed->normal[3 * v + 2]};
    if (avm_normalize3(nv) <= 0) continue;
    int inside = 0;
    double prev_t = 0, prev_f = level;
    for (double t = step; t <= reach; t += step) {
      double q[3] = {p[0] - t * nv[0], p[1] - t * nv[1], p[2] - t * nv[2]};
      double fv = sample_field(seg, field, q);
      if (fv >= level) inside = 1;
      else if (inside || t > 2.0 * smax) {
        if (!inside) break; /* never entered the slab: a grazing normal */
        double te = prev_t + (prev_f - level) / (prev_f - fv) * (t - prev_t);
        double e[3] = {p[0] - te * nv[0], p[1] - te * nv[1], p[2] - te * nv[2]}, ne[3];
        field_normal(seg, field, e, grad_h, ne);
        if (avm_dot3(ne, nv) < -0.5) {
          paired[v] = 1;
          chord[n_paired++] = te;
          for (int a = 0; a < 3; ++a) mid[3 * v + a] = p[a] - 0.5 * te * nv[a];
        }
        break;
      }
      prev_t = t;
      prev_f = fv;
    }
  }
  if (n_paired < 3) {
    st = avm_fail(ctx, AVM_ERR_FORMAT, "no opposite sides found across the slab (is the label a thin sheet?)");
    goto done;
  }
  *paired_fraction = (double)n_paired / (double)n;
  qsort(chord, n_paired, sizeof *chord, cmp_double);
  *thickness_mm = chord[n_paired / 2];
  /* pieces of one side: edges between paired vertices whose normals agree */
  for (size_t v = 0; v < n; ++v) parent[v] = v;
  for (size_t t = 0; t < nt; ++t)
    for (int e = 0; e < 3; ++e) {
      size_t a = (size_t)closed->tri[3 * t + e], b = (size_t)closed->tri[3 * t + (e + 1) % 3];
      if (!paired[a] || !paired[b]) continue;
      if (avm_dot3(closed->normal + 3 * a, closed->normal + 3 * b) < EDGE_NORMAL_DOT) continue;
      size_t ra = find_root(parent, a), rb = find_root(parent, b);
      if (ra != rb) parent[ra] = rb;
    }
  for (size_t v = 0; v < n; ++v)
    if (paired[v]) size[find_root(parent, v)]++;
  size_t n_pieces = 0;
  for (size_t v = 0; v < n; ++v)
    if (paired[v] && find_root(parent, v) == v && size[v] >= 8) pieces[n_pieces++] = (Piece){v, size[v]};
  qsort(pieces, n_pieces, sizeof *pieces, cmp_piece);
  /* take pieces, largest first, unless they repeat a taken piece's midpoints */
  size_t n_taken = 0;
  const double dup = 0.5 * smin;
  for (size_t k = 0; k < n_pieces; ++k) {
    size_t root = pieces[k].root;
    if (n_taken) {
      AvmBvh* bvh = avm_bvh_build(ctx, taken_xyz, n_taken, NULL, 0);
      if (!bvh) {
        st = avm_context_status(ctx);
        goto done;
      }
      size_t repeats = 0;
      for (size_t v = 0; v < n; ++v)
        if (paired[v] && find_root(parent, v) == root && avm_bvh_closest(bvh, mid + 3 * v, NULL, NULL) < dup) ++repeats;
      avm_bvh_destroy(bvh);
      if (2 * repeats >= pieces[k].size) continue;
    }
    for (size_t v = 0; v < n; ++v)
      if (paired[v] && find_root(parent, v) == root) {
        taken[v] = 1;
        memcpy(taken_xyz + 3 * n_taken, mid + 3 * v, 3 * sizeof(double));
        ++n_taken;
      }
  }
  /* Grow the taken side over the vertices with no chord of their own (holes in it, and the rim
   * round it up to the rim's crest, where the normal turns past the sheet's plane, within a
   * chord and a voxel of the side) and over pieces too small to count: they move inward by
   * half the median chord. */
  if (grow_side(ctx, closed, paired, pieces, n_pieces, parent, 0.5 * *thickness_mm, *thickness_mm + smax, taken, mid) != AVM_OK) {
    st = avm_context_status(ctx);
    goto done;
  }
  /* the sheet: triangles of taken vertices, at their midpoints */
  size_t np = 0, ntri = 0;
  for (size_t v = 0; v < n; ++v) remap[v] = -1;
  for (size_t t = 0; t < nt; ++t) {
    const int32_t* c = closed->tri + 3 * t;
    if (taken[c[0]] && taken[c[1]] && taken[c[2]]) {
      ++ntri;
      for (int e = 0; e < 3; ++e)
        if (remap[c[e]] < 0) remap[c[e]] = (int32_t)np++;
    }
  }
  if (ntri == 0) {
    st = avm_fail(ctx, AVM_ERR_FORMAT, "the slab has no side whose opposite side was found");
    goto done;
  }
  sheet->xyz = (double*)malloc(3 * np * sizeof(double));
  sheet->tri = (int32_t*)malloc(3 * ntri * sizeof(int32_t));
  if (!sheet->xyz || !sheet->tri) {
    avm_trimesh_free(sheet);
    st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "leaflet mid-surface: out of memory");
    goto done;
  }
  for (size_t v = 0; v < n; ++v)
    if (remap[v] >= 0) memcpy(sheet->xyz + 3 * (size_t)remap[v], mid + 3 * v, 3 * sizeof(double));
  size_t w = 0;
  for (size_t t = 0; t < nt; ++t) {
    const int32_t* c = closed->tri + 3 * t;
    if (taken[c[0]] && taken[c[1]] && taken[c[2]]) {
      for (int e = 0; e < 3; ++e) sheet->tri[3 * w + e] = remap[c[e]];
      ++w;
    }
  }
  sheet->n_points = np;
  sheet->n_triangles = ntri;
done:
  free(mid);
  free(chord);
  free(paired);
  free(parent);
  free(size);
  free(taken);
  free(remap);
  free(pieces);
  free(taken_xyz);
  return st;
}
