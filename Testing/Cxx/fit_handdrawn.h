/* Test helper (header-only): boundary curves the way the viewer's curve widget draws them
 * (Widgets/CurveAnnotationWidget.cxx: vtkPolygonalSurfacePointPlacer +
 * vtkPolygonalSurfaceContourLineInterpolator). A user clicks a few points on the target
 * surface; each click lands on a triangle (here: the centroid of the triangle around the
 * surface vertex nearest to a point of the true curve, as Testing/Gui/GuiTestUtil.cxx
 * clicks) and registers the nearest vertex of that triangle; between consecutive clicks the
 * path follows the shortest path along the surface's edges (Dijkstra, as
 * vtkDijkstraGraphGeodesicPath), vertex positions included at both ends. The polyline is
 * click, its vertex, ..., next click's vertex, next click, its vertex, ... (so a short spike
 * at every click), closed loops run back to the first click's vertex. The result has kinks
 * (zig-zag along triangle edges), uneven point spacing and a point count unrelated to the
 * template's. Landmarks are clicked the same way (triangle centroid near the true point). */
#ifndef AVM_FIT_HANDDRAWN_H
#define AVM_FIT_HANDDRAWN_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_fit.h"
#include "avm/avm_geometry.h"
#include "avm/avm_template.h"
#include "avm_internal.h"

/* Surface component a curve is drawn on (the viewer's AnnotationModel::curveComponent). */
static inline int fhd_curve_component(int curve) {
  if (curve < AVM_FIT_CURVE_ATTACHMENT0) return AVM_COMPONENT_WALL;
  if (curve < AVM_FIT_CURVE_FREE_EDGE0) return AVM_COMPONENT_LEAFLET0 + (curve - AVM_FIT_CURVE_ATTACHMENT0);
  return AVM_COMPONENT_LEAFLET0 + (curve - AVM_FIT_CURVE_FREE_EDGE0);
}

static inline double fhd_d2(const double* a, const double* b) {
  double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
  return x * x + y * y + z * z;
}

/* Vertex adjacency of a triangle surface (CSR, each undirected edge both ways, duplicates
 * kept: harmless for Dijkstra). */
typedef struct FhdGraph {
  size_t n;
  int32_t *off, *adj;
  /* vertex -> triangles */
  int32_t *toff, *tri;
} FhdGraph;

static inline void fhd_graph_free(FhdGraph* g) {
  free(g->off), free(g->adj), free(g->toff), free(g->tri);
  memset(g, 0, sizeof *g);
}

static inline int fhd_graph_build(const AvmSurface* s, FhdGraph* g) {
  memset(g, 0, sizeof *g);
  g->n = s->n_points;
  g->off = (int32_t*)calloc(g->n + 1, sizeof(int32_t));
  g->toff = (int32_t*)calloc(g->n + 1, sizeof(int32_t));
  g->adj = (int32_t*)malloc(6 * s->n_triangles * sizeof(int32_t) + 1);
  g->tri = (int32_t*)malloc(3 * s->n_triangles * sizeof(int32_t) + 1);
  int32_t *fill = (int32_t*)calloc(g->n + 1, sizeof(int32_t)), *tfill = (int32_t*)calloc(g->n + 1, sizeof(int32_t));
  if (!g->off || !g->toff || !g->adj || !g->tri || !fill || !tfill) {
    free(fill), free(tfill), fhd_graph_free(g);
    return 0;
  }
  for (size_t t = 0; t < s->n_triangles; ++t)
    for (int k = 0; k < 3; ++k) g->off[s->triangles[3 * t + k] + 1] += 2, g->toff[s->triangles[3 * t + k] + 1] += 1;
  for (size_t i = 0; i < g->n; ++i) g->off[i + 1] += g->off[i], g->toff[i + 1] += g->toff[i];
  for (size_t t = 0; t < s->n_triangles; ++t)
    for (int k = 0; k < 3; ++k) {
      int32_t a = s->triangles[3 * t + k], b = s->triangles[3 * t + (k + 1) % 3], c = s->triangles[3 * t + (k + 2) % 3];
      g->adj[g->off[a] + fill[a]++] = b;
      g->adj[g->off[a] + fill[a]++] = c;
      g->tri[g->toff[a] + tfill[a]++] = (int32_t)t;
    }
  free(fill), free(tfill);
  return 1;
}

static inline int32_t fhd_nearest_vertex(const AvmSurface* s, const double* p) {
  int32_t best = 0;
  double bd = INFINITY;
  for (size_t i = 0; i < s->n_points; ++i) {
    double d = fhd_d2(s->points + 3 * i, p);
    if (d < bd) bd = d, best = (int32_t)i;
  }
  return best;
}

/* A click near p: the centroid of the triangle around p's nearest vertex whose centroid is
 * nearest to p (GuiTestUtil's onSurfaceNear); *vertex = the triangle's vertex nearest to the
 * centroid (what the cell picker registers). */
static inline void fhd_click(const AvmSurface* s, const FhdGraph* g, const double* p, double out[3], int32_t* vertex) {
  int32_t v = fhd_nearest_vertex(s, p);
  double best = INFINITY;
  memcpy(out, s->points + 3 * v, 3 * sizeof(double));
  *vertex = v;
  for (int32_t k = g->toff[v]; k < g->toff[v + 1]; ++k) {
    const int32_t* t = s->triangles + 3 * g->tri[k];
    double c[3];
    for (int d = 0; d < 3; ++d) c[d] = (s->points[3 * t[0] + d] + s->points[3 * t[1] + d] + s->points[3 * t[2] + d]) / 3.0;
    double dc = fhd_d2(c, p);
    if (dc < best) {
      best = dc;
      memcpy(out, c, sizeof c);
      double bv = INFINITY;
      for (int m = 0; m < 3; ++m)
        if (fhd_d2(s->points + 3 * t[m], c) < bv) bv = fhd_d2(s->points + 3 * t[m], c), *vertex = t[m];
    }
  }
}

/* Dijkstra from a to b along the edges; appends the vertex positions of the path (a first,
 * b last) to out (3 doubles each) and returns the new count. dist/prev/heap are scratch of
 * g->n entries. */
static inline size_t fhd_path(const AvmSurface* s, const FhdGraph* g, int32_t a, int32_t b, double* out, size_t count,
                              double* dist, int32_t* prev, int32_t* heap, int32_t* pos) {
  for (size_t i = 0; i < g->n; ++i) dist[i] = INFINITY, prev[i] = -1, pos[i] = -1;
  size_t hn = 0;
#define FHD_SWAP(i, j)                                           \
  do {                                                           \
    int32_t t_ = heap[i];                                        \
    heap[i] = heap[j], heap[j] = t_, pos[heap[i]] = (int32_t)(i), pos[heap[j]] = (int32_t)(j); \
  } while (0)
  dist[a] = 0, heap[hn] = a, pos[a] = (int32_t)hn++;
  while (hn) {
    int32_t u = heap[0];
    FHD_SWAP(0, hn - 1);
    --hn;
    pos[u] = -2;
    for (size_t i = 0;;) { /* sift down */
      size_t l = 2 * i + 1, r = l + 1, m = i;
      if (l < hn && dist[heap[l]] < dist[heap[m]]) m = l;
      if (r < hn && dist[heap[r]] < dist[heap[m]]) m = r;
      if (m == i) break;
      FHD_SWAP(i, m);
      i = m;
    }
    if (u == b) break;
    for (int32_t k = g->off[u]; k < g->off[u + 1]; ++k) {
      int32_t v = g->adj[k];
      if (pos[v] == -2) continue;
      double nd = dist[u] + sqrt(fhd_d2(s->points + 3 * u, s->points + 3 * v));
      if (nd >= dist[v]) continue;
      dist[v] = nd, prev[v] = u;
      size_t i;
      if (pos[v] < 0) heap[hn] = v, pos[v] = (int32_t)hn, i = hn++;
      else i = (size_t)pos[v];
      while (i > 0 && dist[heap[(i - 1) / 2]] > dist[heap[i]]) { /* sift up */
        FHD_SWAP(i, (i - 1) / 2);
        i = (i - 1) / 2;
      }
    }
  }
#undef FHD_SWAP
  size_t len = 0;
  for (int32_t v = b; v >= 0; v = prev[v]) ++len;
  if (prev[b] < 0 && a != b) len = 1; /* unreachable: just b */
  size_t k = count + len;
  for (int32_t v = b; v >= 0 && k > count; v = prev[v]) memcpy(out + 3 * --k, s->points + 3 * v, 3 * sizeof(double));
  return count + len;
}

/* Append p unless it repeats the last point (the widget's readPath does the same). */
static inline size_t fhd_push(double* out, size_t count, const double* p) {
  if (count && fhd_d2(out + 3 * (count - 1), p) == 0) return count;
  memcpy(out + 3 * count, p, 3 * sizeof(double));
  return count + 1;
}

/* The widget's polyline through `clicks` clicked points (click[k] on the surface, vert[k]
 * its registered vertex): click, geodesic to the next click's vertex, next click, ...; loops
 * run back to the first click's vertex. NULL on failure. */
static inline AvmPolyline* fhd_path_through(AvmContext* ctx, const AvmSurface* s, const FhdGraph* g, const char* name,
                                            const double* click, const int32_t* vert, int clicks, int closed) {
  double* dist = (double*)malloc(g->n * sizeof(double));
  int32_t *prev = (int32_t*)malloc(g->n * sizeof(int32_t)), *heap = (int32_t*)malloc(g->n * sizeof(int32_t)),
          *pos = (int32_t*)malloc(g->n * sizeof(int32_t));
  size_t cap = 3 * g->n + 16;
  double* out = (double*)malloc(3 * cap * sizeof(double));
  double* path = (double*)malloc(3 * g->n * sizeof(double));
  AvmPolyline* line = NULL;
  if (dist && prev && heap && pos && out && path && clicks >= 2) {
    size_t count = 0;
    int ok = 1;
    for (int k = 0; k < clicks && ok; ++k) {
      count = fhd_push(out, count, click + 3 * k);
      if (k == clicks - 1 && !closed) break;
      int next = (k + 1) % clicks;
      size_t m = fhd_path(s, g, vert[k], vert[next], path, 0, dist, prev, heap, pos);
      if (count + m + 2 > cap) ok = 0;
      for (size_t i = 0; i < m && ok; ++i) count = fhd_push(out, count, path + 3 * i);
    }
    if (ok) line = avm_polyline_create(ctx, name, count, out, closed);
  }
  free(dist), free(prev), free(heap), free(pos), free(out), free(path);
  return line;
}

/* Hand-drawn version of curve `truth` on surface s: `clicks` clicks at evenly spaced points
 * of truth (by index, as the GUI test clicks), geodesic paths between them; reversed when
 * reverse. NULL on failure. */
static inline AvmPolyline* fhd_draw_curve(AvmContext* ctx, const AvmSurface* s, const FhdGraph* g,
                                          const AvmPolyline* truth, int clicks, int reverse) {
  const size_t tn = truth->n_points;
  double* click = (double*)malloc(3 * (size_t)(clicks > 0 ? clicks : 1) * sizeof(double));
  int32_t* vert = (int32_t*)malloc((size_t)(clicks > 0 ? clicks : 1) * sizeof(int32_t));
  AvmPolyline* line = NULL;
  if (click && vert && clicks >= 2) {
    for (int k = 0; k < clicks; ++k) {
      int kk = reverse ? clicks - 1 - k : k;
      size_t idx = truth->closed ? (tn * (size_t)kk) / (size_t)clicks : ((tn - 1) * (size_t)kk) / (size_t)(clicks - 1);
      fhd_click(s, g, truth->points + 3 * idx, click + 3 * k, vert + k);
    }
    line = fhd_path_through(ctx, s, g, truth->name, click, vert, clicks, truth->closed);
  }
  free(click), free(vert);
  return line;
}

/* Replace every curve of t by its hand-drawn version (clicks per curve; bit i of
 * reverse_mask reverses curve i) and every landmark by a click near it on the wall.
 * Returns 1 on success. */
static inline int fhd_redraw_targets(AvmContext* ctx, AvmFitTargets* t, const int clicks[AVM_FIT_CURVE_COUNT],
                                     int reverse_mask) {
  FhdGraph g[AVM_COMPONENT_COUNT];
  int ok = 1;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) ok &= fhd_graph_build(t->surfaces[c], &g[c]);
  for (int i = 0; i < AVM_FIT_CURVE_COUNT && ok; ++i) {
    int c = fhd_curve_component(i);
    AvmPolyline* line = fhd_draw_curve(ctx, t->surfaces[c], &g[c], t->curves[i], clicks[i], (reverse_mask >> i) & 1);
    if (!line) {
      ok = 0;
      break;
    }
    avm_polyline_destroy(t->curves[i]);
    t->curves[i] = line;
  }
  if (ok && t->landmarks)
    for (size_t k = 0; k < t->landmarks->count; ++k) {
      double p[3];
      int32_t v;
      fhd_click(t->surfaces[AVM_COMPONENT_WALL], &g[AVM_COMPONENT_WALL], t->landmarks->points[k].xyz, p, &v);
      memcpy(t->landmarks->points[k].xyz, p, sizeof p);
    }
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) fhd_graph_free(&g[c]);
  return ok;
}

#endif
