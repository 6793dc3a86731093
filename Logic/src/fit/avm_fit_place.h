/* Private: the fit's stage-2 placement (avm_fit_place.c) and the chart it rests on
 * (avm_fit_place_chart.c, the sparse solve in avm_fit_place_solve.cxx). Not installed.
 *
 * A chart is a target surface's triangle mesh embedded in the plane by Tutte's barycentric
 * method with mean-value weights (M. S. Floater, "Mean value coordinates", CAGD 20, 2003; the
 * weights of both directions of an edge summed, so the system is symmetric positive definite).
 * A disc (a leaflet) has its boundary loop fixed on a convex polygon (the leaflet's: the unit
 * square with its sides bowed out slightly, avm_fit_place.c): by Tutte's theorem in Floater's form
 * ("Parametrization and smooth approximation of surface triangulations", CAGD 14, 1997) every
 * triangle keeps its orientation and none overlaps another, so the chart is a bijection. A tube (the wall) is embedded on the flat cylinder u mod 1, v in [0, 1], its inflow
 * loop on v = 0 and its outflow loop on v = 1, u the harmonic one-form with period 1 round the
 * tube (S. J. Gortler, C. Gotsman, D. Thurston, "Discrete one-forms on meshes and applications
 * to 3D mesh parameterization", CAGD 23, 2006, who prove this embedding bijective too).
 * Boundary loops other than those (holes) are closed first by a fan round a virtual centre
 * vertex; pieces of the mesh not connected to the main one (islands) are left out. A mesh with a
 * non-manifold edge or vertex is refused with the reason. */
#ifndef AVM_FIT_PLACE_H
#define AVM_FIT_PLACE_H

#include <stddef.h>
#include <stdint.h>

#include "avm_fit_internal.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct AvmPlaceChart {
  int32_t n_surface_vertices, n_surface_triangles; /* the surface's own, same ids */
  int32_t nv, nt;          /* all vertices and triangles: the surface's, then the hole fans' */
  double* xyz;             /* 3 per vertex */
  int32_t* tri;            /* 3 per triangle; tri[3t] = -1: left out (an island or degenerate) */
  int32_t* loop_offset;    /* boundary loops of the main piece before hole filling: vertex ids */
  int32_t* loop;           /*   in order, loop k = loop[loop_offset[k] .. loop_offset[k + 1]) */
  int32_t n_loops;
  int32_t holes_filled, island_triangles;
  int periodic;            /* a tube: u is taken modulo 1 */
  double* turn;            /* tube: each vertex's angle round the valve axis, in turns [0, 1) */
  double* uv;              /* 2 per vertex once solved (a tube's u lifted near turn) */
  int32_t flipped;         /* triangles whose chart orientation disagrees with the majority */
  /* point location: a bucket grid over the chart */
  int32_t gu, gv;
  double u0, v0, du, dv;
  int32_t* cell_offset;
  int32_t* cell_item;      /* triangle ids */
  int8_t* cell_shift;      /* tube: the period the triangle's copy is shifted by */
} AvmPlaceChart;

/* Topology of surface (vertex positions xyz, n_v of them; n_t triangles): the main piece (the
 * most triangles), its boundary loops, refusals. On failure returns 0 and writes why. */
int avm_place_chart_init(AvmPlaceChart* c, const double* xyz, int32_t n_v, const int32_t* tri, int32_t n_t, char* why,
                         size_t why_size);
void avm_place_chart_free(AvmPlaceChart* c);

/* Close every boundary loop except keep_a and keep_b (loop indices; -1: none) by a fan. */
int avm_place_chart_fill_holes(AvmPlaceChart* c, int32_t keep_a, int32_t keep_b);

/* Solve for the interior vertices' uv with fixed[v] (1: uv[2v..2v+1] given) held; a tube needs
 * c->turn set first. Returns 0 (why written) when the solve fails or the chart is not an
 * embedding (a triangle turned over). Builds the point locator. */
int avm_place_chart_solve(AvmContext* ctx, AvmPlaceChart* c, const uint8_t* fixed, char* why, size_t why_size);

/* 3-D point of chart point (u, v) (barycentric on the triangle that holds it; a point outside
 * the chart is clamped onto the nearest triangle found). Returns the triangle id, -1 when none. */
int32_t avm_place_chart_point(const AvmPlaceChart* c, double u, double v, double out[3]);

/* Chart point of a 3-D point p on surface triangle t (its closest point there). Returns 0 when t
 * is left out of the chart. A tube's u comes lifted near turn of t's first vertex. */
int avm_place_chart_uv(const AvmPlaceChart* c, int32_t t, const double p[3], double uv[2]);

/* Eigen bridge (avm_fit_place_solve.cxx): solve the symmetric positive definite n x n system
 * given as n_entries triplets (duplicates summed) for n_rhs right-hand sides stored one after
 * another in rhs (overwritten with the solutions). Returns 0 on success. */
int avm_fit_place_solve_spd(int32_t n, size_t n_entries, const int32_t* row, const int32_t* col, const double* val,
                            int n_rhs, double* rhs);

/* ---- the placement (avm_fit_place.c, the wall in avm_fit_place_wall.c) ---- */

/* Chart of component c's target surface (topology only; why written on failure). */
int avm_place_chart_of_target(AvmPlaceChart* ch, const AvmFitState* s, int c, char* why, size_t n);
/* The chart's boundary loop nearest (mean distance) to the partners y of nodes ids[0..count),
 * other than loop skip; -1 when none. *mean_out (may be NULL) gets that distance. */
int32_t avm_place_nearest_loop(const AvmPlaceChart* ch, const double* y, const int32_t* ids, int32_t count, int32_t skip,
                               double* mean_out);
/* Cumulative arc lengths of loop k (its vertex count + 1 values, the last the loop's length). */
double* avm_place_loop_lengths(const AvmPlaceChart* ch, int32_t k);
/* Arc-length parameter on loop k (cum from avm_place_loop_lengths) of its point nearest p. */
double avm_place_loop_param(const AvmPlaceChart* ch, int32_t k, const double* cum, const double p[3]);
/* Fractions (0..1, by the template's own arc length) of rows j0..j1 along column i of grid g. */
void avm_place_template_fractions(const AvmFitState* s, const AvmComponentGrid* g, int32_t i, int32_t j0, int32_t j1,
                                  double* f);
/* Chart point of p's closest point on component c's target. Returns 0 when it is off the chart. */
int avm_place_locate(const AvmFitState* s, const AvmPlaceChart* ch, int c, const double p[3], double uv[2]);
/* The wall's nodes into xnew (interior rows; rims and crown stay on their partners); crown: the
 * attachment row. Returns 0 with why written when the wall cannot be placed. */
int avm_place_wall(AvmFitState* s, const AvmComponentGrid* g, int32_t crown, double* xnew, AvmFitPlaceReport* rep,
                   char* why, size_t wn);

/* Stage 2 by placement: every component's nodes from a chart of its target (see avm_fit.h,
 * place_template). x_old holds the old stage 2's layout (boundary on its partners, interior
 * smoothed); where a component cannot be charted, or where a node's placed position leaves a
 * corner of the fold definition invalid that the old one did not, the old positions stay. Fills
 * rep (may be NULL). */
AvmStatus avm_fit_place(AvmFitState* s, const AvmQuadMesh* templ, const double* x_old, AvmFitPlaceReport* rep);

#ifdef __cplusplus
}
#endif
#endif
