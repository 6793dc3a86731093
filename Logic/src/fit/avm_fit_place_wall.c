/* Stage 2's placement of the wall (avm_fit_place.h).
 *
 * The target tube's chart is the flat cylinder (u mod 1, v in [0, 1]; inflow loop v = 0, outflow
 * loop v = 1). The template's inflow rim, crown (attachment row) and outflow rim nodes lie in it as
 * three node curves that go once round, in column order (a crown partner stacked over its
 * predecessor near a commissure is moved just past it in u, at most 0.01 turns). Each band (rim to
 * crown, crown to rim) is the strip between two of them; t (0 on the lower curve, 1 on the upper,
 * linear in v at each u) makes it a rectangle, on which a fine structured mesh (three vertices per
 * template cell side) is laid and put onto the target through the chart. That band mesh is charted
 * again by the same Tutte method, on the flat cylinder with its lower row on v = 0 and upper row on
 * v = 1 by arc length: with mean-value weights from its 3-D positions the second chart is near
 * harmonic on the surface, so the template's columns, straight there from lower node to upper node
 * with rows at the template's fractions (convex trapezoids), meet a steep crown across rather than
 * along it; a band that is 0-2 mm high keeps its rows evenly spaced in that height. Each band's
 * height per column is the valve's own (the crown's height over the rim there), not the
 * template's. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fit_place.h"
#include "avm_vec3.h"

/* ---------------------------------------------------------------------- wall */

/* Piecewise linear v(u) through (u_k, v_k), k = 0..n-1 increasing, periodic in u with period 1. */
static double curve_at(const double* cu, const double* cv, int32_t n, double u) {
  double base = floor((u - cu[0]));
  double x = u - base; /* in [cu[0], cu[0] + 1) */
  int32_t lo = 0, hi = n; /* find k with cu[k] <= x < cu[k+1] (cu[n] = cu[0] + 1) */
  while (hi - lo > 1) {
    const int32_t mid = (lo + hi) / 2;
    if (cu[mid] <= x) lo = mid;
    else hi = mid;
  }
  const double ua = cu[lo], ub = lo + 1 < n ? cu[lo + 1] : cu[0] + 1;
  const double va = cv[lo], vb = lo + 1 < n ? cv[lo + 1] : cv[0];
  const double f = ub > ua ? (x - ua) / (ub - ua) : 0;
  return va + f * (vb - va);
}

/* Unwrap a sequence of chart u values (steps in (-1/2, 1/2)) and orient it. A node whose u does
 * not exceed its predecessor's (a crown partner stacked above the one before it near a
 * commissure) is moved just past it, at most kMaxStackTurn turns. Where that is not enough, or
 * the row's ends overlap (its two scallops' partners cross at the commissure where it starts), and
 * arc (the nodes' arc-length fractions round their closed row, or NULL) is given, the row is made
 * increasing instead by its running maximum blended with its arc-length fractions (kArcShare of
 * them, more where the ends overlap), so that nothing goes back round the chart. 0 when the
 * sequence is still not strictly increasing once round. */
static const double kMaxStackTurn = 0.01, kArcShare = 0.1;
static int unwrap_sequence(double* u, int32_t n, double sign, const double* arc) {
  for (int32_t i = 0; i < n; ++i) u[i] *= sign;
  for (int32_t i = 1; i < n; ++i) u[i] -= floor(u[i] - u[i - 1] + 0.5);
  const double step = 1e-4 / n, u0 = u[0];
  int ok = 1;
  for (int32_t i = 1; i < n && ok; ++i) /* stacked nodes just past their predecessors */
    if (!(u[i] > u[i - 1])) {
      ok = u[i - 1] + step - u[i] <= kMaxStackTurn;
      if (ok) u[i] = u[i - 1] + step;
    }
  ok = ok && u[n - 1] < u0 + 1;
  if (ok || !arc) return ok;
  /* the running maximum (of the values as they are now: each at least the located one, and no
   * stacked node moved more than kMaxStackTurn), blended with the arc-length fractions: kArcShare,
   * more where the row's ends overlap */
  for (int32_t i = 1; i < n; ++i) u[i] = fmax(u[i - 1], u[i]);
  const double span = u[n - 1] - u0, a_end = arc[n - 1];
  double w = kArcShare;
  if (span >= 1 && span > a_end) w = fmax(w, fmin(1.0, (span - 1) / (span - a_end) + 0.05));
  for (int32_t i = 1; i < n; ++i) u[i] = (1 - w) * u[i] + w * (u0 + arc[i]);
  return u[n - 1] < u0 + 1;
}

/* Fine band mesh: kFine vertices per template cell side. */
enum { kFine = 3 };

/* Arc-length fractions of a closed row of n points (3 each), from point 0, into f. */
static void closed_fractions(const double* p, int32_t n, double* f) {
  double total = 0;
  f[0] = 0;
  for (int32_t i = 1; i < n; ++i) f[i] = f[i - 1] + avm_dist3(p + 3 * i, p + 3 * (i - 1));
  total = f[n - 1] + avm_dist3(p, p + 3 * (n - 1));
  for (int32_t i = 0; i < n; ++i) f[i] = total > 0 ? f[i] / total : (double)i / n;
}

/* One band, rows j0..j1 of grid g, between the lower node curve (lu, lv) and the upper one (hu, hv)
 * of the wall's chart ch (u unwrapped and increasing, in the chart's orientation times sign). A fine
 * structured mesh of the band is laid on the target through ch (its vertices on the surface), then
 * embedded on the flat cylinder by the same Tutte method with its own mean-value weights, its lower
 * row on v = 0 and its upper row on v = 1, each by arc length; that second chart is near harmonic
 * in 3-D, so columns meet a steep crown across rather than along it. The template's columns are
 * straight there from the lower node to the upper node, rows at the template's fractions: convex
 * trapezoids, mapped back through both charts and onto the target. */
static int place_band(AvmFitState* s, const AvmPlaceChart* ch, const AvmComponentGrid* g, int32_t j0, int32_t j1,
                      const double* lu, const double* lv, const double* hu, const double* hv, double sign, double* xnew,
                      char* why, size_t wn) {
  const int32_t nu = g->nu, NU = kFine * nu, NR = kFine * (j1 - j0) + 1;
  const size_t nv = (size_t)NU * NR, nt = 2 * (size_t)NU * (size_t)(NR - 1);
  double* xyz = (double*)malloc(3 * nv * sizeof(double));
  int32_t* tri = (int32_t*)malloc(3 * nt * sizeof(int32_t));
  uint8_t* fixed = (uint8_t*)calloc(nv, 1);
  double* f = (double*)malloc(((size_t)NU + (size_t)(j1 - j0) + 1) * sizeof(double));
  AvmPlaceChart band;
  memset(&band, 0, sizeof band);
  int ok = xyz && tri && fixed && f;
  if (!ok) snprintf(why, wn, "out of memory for the band mesh");
  for (int32_t J = 0; ok && J < NR; ++J)
    for (int32_t I = 0; I < NU; ++I) {
      const int32_t i = I / kFine;
      const double fr = (double)(I % kFine) / kFine;
      const double lu1 = i + 1 < nu ? lu[i + 1] : lu[0] + 1, hu1 = i + 1 < nu ? hu[i + 1] : hu[0] + 1;
      const double bu = lu[i] + fr * (lu1 - lu[i]), tu = hu[i] + fr * (hu1 - hu[i]), t = (double)J / (NR - 1);
      const double u = bu + t * (tu - bu), vl = curve_at(lu, lv, nu, u), vh = curve_at(hu, hv, nu, u);
      if (avm_place_chart_point(ch, sign * u, vl + t * (vh > vl ? vh - vl : 0.0), xyz + 3 * ((size_t)J * NU + I)) < 0) {
        ok = 0, snprintf(why, wn, "the band mesh falls outside the wall's chart");
        break;
      }
    }
  size_t k = 0;
  for (int32_t J = 0; ok && J + 1 < NR; ++J)
    for (int32_t I = 0; I < NU; ++I) {
      const int32_t a = J * NU + I, b = J * NU + (I + 1) % NU, c = (J + 1) * NU + (I + 1) % NU, d = (J + 1) * NU + I;
      tri[k++] = a, tri[k++] = b, tri[k++] = c, tri[k++] = a, tri[k++] = c, tri[k++] = d;
    }
  if (ok) ok = avm_place_chart_init(&band, xyz, (int32_t)nv, tri, (int32_t)nt, why, wn);
  if (ok && (band.n_loops != 2 || band.island_triangles)) ok = 0, snprintf(why, wn, "the band mesh is not a tube (%d boundary loops)", band.n_loops);
  if (ok) {
    band.periodic = 1;
    band.turn = (double*)malloc(nv * sizeof(double));
    band.uv = (double*)calloc(2 * nv, sizeof(double));
    if (!band.turn || !band.uv) ok = 0, snprintf(why, wn, "out of memory for the band chart");
  }
  for (int32_t J = 0; ok && J < NR; ++J)
    for (int32_t I = 0; I < NU; ++I) band.turn[(size_t)J * NU + I] = (double)I / NU;
  for (int side = 0; ok && side < 2; ++side) {
    const int32_t J = side ? NR - 1 : 0;
    closed_fractions(xyz + 3 * (size_t)J * NU, NU, f);
    for (int32_t I = 0; I < NU; ++I) {
      const size_t v = (size_t)J * NU + I;
      band.uv[2 * v] = f[I], band.uv[2 * v + 1] = side, fixed[v] = 1;
    }
  }
  if (ok) ok = avm_place_chart_solve(s->ctx, &band, fixed, why, wn);
  if (ok && band.flipped) ok = 0, snprintf(why, wn, "%d triangles turned over in the band chart", band.flipped);
  double* tf = f + NU;
  for (int32_t i = 0; ok && i < nu; ++i) {
    const double ub = band.uv[2 * (size_t)(kFine * i)], ut = band.uv[2 * ((size_t)(NR - 1) * NU + kFine * i)];
    avm_place_template_fractions(s, g, i, j0, j1, tf);
    for (int32_t j = j0 + 1; j < j1; ++j) {
      const double t = tf[j - j0];
      double p[3];
      const int32_t id = g->first_node + j * nu + i;
      if (avm_place_chart_point(&band, ub + t * (ut - ub), t, p) < 0) {
        ok = 0, snprintf(why, wn, "node %d falls outside the band chart", id);
        break;
      }
      if (s->bvh[AVM_COMPONENT_WALL]) avm_bvh_closest(s->bvh[AVM_COMPONENT_WALL], p, xnew + 3 * id, NULL);
      else memcpy(xnew + 3 * id, p, sizeof p);
    }
  }
  avm_place_chart_free(&band);
  free(xyz), free(tri), free(fixed), free(f);
  return ok;
}

int avm_place_wall(AvmFitState* s, const AvmComponentGrid* g, int32_t crown, double* xnew, AvmFitPlaceReport* rep,
                      char* why, size_t wn) {
  const int c = AVM_COMPONENT_WALL;
  const int32_t nu = g->nu, nv = g->nv, first = g->first_node;
  AvmPlaceChart ch;
  int ok = avm_place_chart_of_target(&ch, s, c, why, wn);
  int32_t* ids = (int32_t*)malloc(3 * (size_t)nu * sizeof(int32_t));
  double* seq = (double*)malloc(6 * (size_t)nu * sizeof(double)); /* u, v of rim, crown, rim */
  uint8_t* fixed = NULL;
  double* cum[2] = {NULL, NULL};
  if (ok && (!ids || !seq)) ok = 0, snprintf(why, wn, "out of memory");
  int32_t loop_in = -1, loop_out = -1;
  double axis[3] = {0, 0, 0}, centre[3] = {0, 0, 0}, e1[3], e2[3];
  if (ok) {
    for (int32_t i = 0; i < nu; ++i)
      ids[i] = first + i, ids[nu + i] = first + crown * nu + i, ids[2 * nu + i] = first + (nv - 1) * nu + i;
  }
  if (ok && rep) /* columns of no height: reported, whatever the placement makes of them */
    for (int band = 0; band < 2; ++band)
      for (int32_t i = 0; i < nu; ++i) {
        const int32_t lo = ids[band * nu + i], hi = ids[(band + 1) * nu + i];
        const double h = avm_dist3(s->y + 3 * lo, s->y + 3 * hi), *at = s->y + 3 * (band ? lo : hi); /* the crown node */
        if (!(h < AVM_FIT_FLAT_BAND_MM)) continue;
        if (!rep->flat_columns++)
          snprintf(rep->flat_where, sizeof rep->flat_where,
                   "wall column %d, rows %d-%d, at LPS (%.2f, %.2f, %.2f): the crown meets the %s rim there (%.4f mm "
                   "apart), so the band's quads have no height",
                   i, band ? crown + 1 : 1, band ? nv - 2 : crown - 1, at[0], at[1], at[2], band ? "outflow" : "inflow", h);
      }
  if (ok) {
    loop_in = avm_place_nearest_loop(&ch, s->y, ids, nu, -1, NULL);
    loop_out = loop_in >= 0 ? avm_place_nearest_loop(&ch, s->y, ids + 2 * nu, nu, loop_in, NULL) : -1;
    if (loop_out < 0) ok = 0, snprintf(why, wn, "the target has %d boundary loops, not an open tube's two", ch.n_loops);
  }
  if (ok) {
    double top[3] = {0, 0, 0};
    for (int32_t i = 0; i < nu; ++i)
      for (int d = 0; d < 3; ++d) centre[d] += s->y[3 * ids[i] + d] / nu, top[d] += s->y[3 * ids[2 * nu + i] + d] / nu;
    avm_sub3(top, centre, axis);
    if (!(avm_normalize3(axis) > 0)) ok = 0, snprintf(why, wn, "the rims' centres coincide");
    double t[3] = {1, 0, 0};
    if (fabs(axis[0]) > 0.8) t[0] = 0, t[1] = 1;
    avm_cross3(axis, t, e1);
    avm_normalize3(e1);
    avm_cross3(axis, e1, e2);
  }
  if (ok && !avm_place_chart_fill_holes(&ch, loop_in, loop_out)) ok = 0, snprintf(why, wn, "out of memory");
  if (ok) {
    ch.periodic = 1;
    ch.turn = (double*)malloc((size_t)ch.nv * sizeof(double) + 1);
    ch.uv = (double*)calloc(2 * (size_t)ch.nv + 1, sizeof(double));
    fixed = (uint8_t*)calloc((size_t)ch.n_surface_vertices + 1, 1);
    cum[0] = avm_place_loop_lengths(&ch, loop_in), cum[1] = avm_place_loop_lengths(&ch, loop_out);
    if (!ch.turn || !ch.uv || !fixed || !cum[0] || !cum[1]) ok = 0, snprintf(why, wn, "out of memory");
  }
  for (int32_t v = 0; ok && v < ch.nv; ++v) {
    double d[3];
    avm_sub3(ch.xyz + 3 * v, centre, d);
    const double a = atan2(avm_dot3(d, e2), avm_dot3(d, e1)) / (2 * AVM_PI);
    ch.turn[v] = a - floor(a);
  }
  for (int side = 0; ok && side < 2; ++side) { /* rims: v = 0 / 1, u by arc length, turning with the angle */
    const int32_t k = side ? loop_out : loop_in, b = ch.loop_offset[k], m = ch.loop_offset[k + 1] - b;
    double winding = 0;
    for (int32_t j = 0; j < m; ++j) {
      const double dt = ch.turn[ch.loop[b + (j + 1) % m]] - ch.turn[ch.loop[b + j]];
      winding += dt - floor(dt + 0.5);
    }
    if (fabs(fabs(winding) - 1) > 0.01) {
      ok = 0, snprintf(why, wn, "the %s boundary goes %.2f times round the valve axis, not once", side ? "outflow" : "inflow", winding);
      break;
    }
    const double L = cum[side][m], dir = winding > 0 ? 1 : -1;
    double sx = 0, sy = 0;
    for (int32_t j = 0; j < m; ++j) {
      const double a = 2 * AVM_PI * (ch.turn[ch.loop[b + j]] - dir * cum[side][j] / L);
      sx += cos(a), sy += sin(a);
    }
    const double offset = atan2(sy, sx) / (2 * AVM_PI);
    for (int32_t j = 0; j < m; ++j) {
      const int32_t v = ch.loop[b + j];
      double u = offset + dir * cum[side][j] / L;
      u = ch.turn[v] + (u - ch.turn[v] - floor(u - ch.turn[v] + 0.5));
      if (fabs(u - ch.turn[v]) > 0.25) {
        ok = 0, snprintf(why, wn, "the %s boundary's arc length departs from its angle round the axis by %.0f degrees",
                         side ? "outflow" : "inflow", 360 * fabs(u - ch.turn[v]));
        break;
      }
      ch.uv[2 * v] = u, ch.uv[2 * v + 1] = side, fixed[v] = 1;
    }
  }
  if (ok) ok = avm_place_chart_solve(s->ctx, &ch, fixed, why, wn);
  if (ok && ch.flipped) ok = 0, snprintf(why, wn, "%d triangles turned over in the chart", ch.flipped);
  /* the three node curves in the chart, oriented as the template's columns run */
  double *su = seq, *sv = seq + 3 * nu;
  for (int32_t i = 0; ok && i < 3 * nu; ++i) {
    double uv[2];
    if (!avm_place_locate(s, &ch, c, s->y + 3 * ids[i], uv)) ok = 0, snprintf(why, wn, "partner of node %d is off the chart", ids[i]);
    su[i] = uv[0], sv[i] = uv[1];
  }
  double sign = 1;
  if (ok) {
    double turn = 0;
    for (int32_t i = 0; i < nu; ++i) turn += su[(i + 1) % nu] - su[i] - floor(su[(i + 1) % nu] - su[i] + 0.5);
    sign = turn < 0 ? -1 : 1;
    static const char* const names[3] = {"inflow rim", "crown", "outflow rim"};
    double* arc = (double*)malloc((size_t)nu * sizeof(double));
    if (!arc) ok = 0, snprintf(why, wn, "out of memory");
    for (int r = 0; ok && r < 3; ++r) {
      double pts_total = 0;
      arc[0] = 0;
      for (int32_t i = 1; i < nu; ++i) arc[i] = arc[i - 1] + avm_dist3(s->y + 3 * ids[r * nu + i], s->y + 3 * ids[r * nu + i - 1]);
      pts_total = arc[nu - 1] + avm_dist3(s->y + 3 * ids[r * nu], s->y + 3 * ids[r * nu + nu - 1]);
      for (int32_t i = 0; i < nu; ++i) arc[i] = pts_total > 0 ? arc[i] / pts_total : (double)i / nu;
      if (!unwrap_sequence(su + r * nu, nu, sign, arc))
        ok = 0, snprintf(why, wn, "the %s nodes' partners do not follow each other round the chart", names[r]);
    }
    free(arc);
    for (int r = 1; ok && r < 3; ++r) { /* each curve's column i within half a turn of the one below */
      const double shift = floor(su[(r - 1) * nu] - su[r * nu] + 0.5);
      for (int32_t i = 0; i < nu; ++i) su[r * nu + i] += shift;
    }
  }
  for (int band = 0; ok && band < 2; ++band) {
    const double *lu = su + band * nu, *lv = sv + band * nu, *hu = su + (band + 1) * nu, *hv = sv + (band + 1) * nu;
    const int32_t j0 = band ? crown : 0, j1 = band ? nv - 1 : crown;
    ok = place_band(s, &ch, g, j0, j1, lu, lv, hu, hv, sign, xnew, why, wn);
  }
  if (rep) rep->holes_filled[c] = ch.holes_filled, rep->island_triangles[c] = ch.island_triangles;
  free(ids), free(seq), free(fixed), free(cum[0]), free(cum[1]);
  avm_place_chart_free(&ch);
  return ok;
}

