/* Leaflet-wall coupling weights and the leaflets' aortic side, for the FE writers. */
#include <stdio.h>
#include <stdlib.h>

#include "avm_fe_write.h"
#include "avm_vec3.h"

double avm_fe_attach_tolerance(const AvmFeMesh* fe) {
  double tol = 1.0;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
    if (2.0 * fe->thickness[c] > tol) tol = 2.0 * fe->thickness[c];
  return tol;
}

/* Point of the bilinear quad x0..x3 at (r, s) in [0,1]^2 (r along x0->x1, s along x0->x3). */
static void bilinear(const double* x[4], double r, double s, double out[3], double w[4]) {
  w[0] = (1 - r) * (1 - s);
  w[1] = r * (1 - s);
  w[2] = r * s;
  w[3] = (1 - r) * s;
  for (int k = 0; k < 3; ++k) out[k] = w[0] * x[0][k] + w[1] * x[1][k] + w[2] * x[2][k] + w[3] * x[3][k];
}

static double clamp01(double v) { return v < 0 ? 0 : v > 1 ? 1 : v; }

/* Nearest point of the quad to p: projected Gauss-Newton from the centre, then every edge
 * (the minimum can lie on the boundary, where the clamped iteration may stall). */
static double nearest_on_quad(const double* x[4], const double p[3], double w[4]) {
  double r = 0.5, s = 0.5, best = INFINITY, pt[3], tw[4];
  for (int it = 0; it < 30; ++it) {
    double dr[3], ds[3], d[3];
    for (int k = 0; k < 3; ++k) {
      dr[k] = (1 - s) * (x[1][k] - x[0][k]) + s * (x[2][k] - x[3][k]);
      ds[k] = (1 - r) * (x[3][k] - x[0][k]) + r * (x[2][k] - x[1][k]);
    }
    bilinear(x, r, s, pt, tw);
    avm_sub3(p, pt, d);
    double a = avm_dot3(dr, dr), b = avm_dot3(dr, ds), c = avm_dot3(ds, ds);
    double det = a * c - b * b;
    if (!(det > 1e-300)) break;
    double gr = avm_dot3(dr, d), gs = avm_dot3(ds, d);
    double nr = clamp01(r + (c * gr - b * gs) / det), ns = clamp01(s + (a * gs - b * gr) / det);
    int done = fabs(nr - r) < 1e-12 && fabs(ns - s) < 1e-12;
    r = nr;
    s = ns;
    if (done) break;
  }
  bilinear(x, r, s, pt, w);
  best = avm_dist3(p, pt);
  for (int e = 0; e < 4; ++e) {
    const double* a = x[e];
    const double* b = x[(e + 1) % 4];
    double ab[3], ap[3];
    avm_sub3(b, a, ab);
    avm_sub3(p, a, ap);
    double len2 = avm_dot3(ab, ab);
    double t = len2 > 0 ? clamp01(avm_dot3(ap, ab) / len2) : 0.0;
    /* (r, s) of the point at t along edge e: 0 (x0->x1), 1 (x1->x2), 2 (x2->x3), 3 (x3->x0). */
    double er = e == 0 ? t : e == 1 ? 1 : e == 2 ? 1 - t : 0;
    double es = e == 0 ? 0 : e == 1 ? t : e == 2 ? 1 : 1 - t;
    bilinear(x, er, es, pt, tw);
    double dist = avm_dist3(p, pt);
    if (dist < best - 1e-12) {
      best = dist;
      for (int k = 0; k < 4; ++k) w[k] = tw[k];
    }
  }
  return best;
}

AvmStatus avm_fe_attach_points(AvmContext* ctx, const AvmFeMesh* fe, double tolerance, AvmFeAttachPoint** out,
                               size_t* count) {
  *out = NULL;
  *count = 0;
  size_t total = 0;
  const AvmFeNodeSet* sets[3];
  for (int k = 0; k < 3; ++k) {
    char name[32];
    snprintf(name, sizeof name, "leaflet%d_attachment", k);
    sets[k] = avm_fe_find_set(fe, name);
    if (!sets[k]) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe: no node set %s", name);
    total += sets[k]->count;
  }
  AvmFeAttachPoint* pts = (AvmFeAttachPoint*)calloc(total ? total : 1, sizeof *pts);
  if (!pts) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for the attachment points");
  const int npe = fe->nodes_per_element;
  size_t n = 0;
  for (int k = 0; k < 3; ++k)
    for (size_t i = 0; i < sets[k]->count; ++i) {
      AvmFeAttachPoint* ap = &pts[n++];
      ap->node = sets[k]->ids[i];
      ap->distance = INFINITY;
      const double* p = fe->xyz + 3 * (size_t)ap->node;
      for (size_t m = 0; m < fe->n_tie_master; ++m) {
        /* The lumen face: a shell's own quad, a solid's bottom face (layer 0 is the lumen). */
        const int32_t* v = fe->conn + (size_t)npe * (size_t)fe->tie_master[m];
        const double* x[4] = {fe->xyz + 3 * (size_t)v[0], fe->xyz + 3 * (size_t)v[1], fe->xyz + 3 * (size_t)v[2],
                              fe->xyz + 3 * (size_t)v[3]};
        double w[4];
        double d = nearest_on_quad(x, p, w);
        if (d < ap->distance - 1e-12) {
          ap->distance = d;
          for (int j = 0; j < 4; ++j) {
            ap->nodes[j] = v[j];
            ap->weights[j] = w[j];
          }
        }
      }
      if (!(ap->distance <= tolerance)) {
        AvmStatus st = avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                                "fe: leaflet%d attachment node %d is %.3g mm from the nearest wall face at the crown "
                                "(tolerance %.3g mm): the leaflet cannot be coupled to the wall",
                                k, ap->node + 1, ap->distance, tolerance);
        free(pts);
        return st;
      }
    }
  *out = pts;
  *count = n;
  return AVM_OK;
}

int avm_fe_leaflet_aortic_sign(const AvmFeMesh* fe, int leaflet) {
  const AvmFeNodeSet* in = avm_fe_find_set(fe, "wall_inflow");
  const AvmFeNodeSet* out = avm_fe_find_set(fe, "wall_outflow");
  double c_in[3] = {0, 0, 0}, c_out[3] = {0, 0, 0}, axis[3];
  for (size_t i = 0; in && i < in->count; ++i) avm_add3(c_in, fe->xyz + 3 * (size_t)in->ids[i], c_in);
  for (size_t i = 0; out && i < out->count; ++i) avm_add3(c_out, fe->xyz + 3 * (size_t)out->ids[i], c_out);
  if (in && in->count) avm_scale3(c_in, 1.0 / (double)in->count, c_in);
  if (out && out->count) avm_scale3(c_out, 1.0 / (double)out->count, c_out);
  avm_sub3(c_out, c_in, axis);
  avm_normalize3(axis);
  /* Aortic side: towards the outflow (closed cusps) and towards the sinus wall (radially
   * outward, which dominates for open cusps); the sum of both components of the vector area. */
  double score = 0.0;
  const int npe = fe->nodes_per_element;
  for (size_t e = 0; e < fe->surface_quads; ++e) {
    if (fe->component[e] != 1 + leaflet) continue;
    const int32_t* v = fe->conn + (size_t)npe * e;
    const double *x0 = fe->xyz + 3 * (size_t)v[0], *x1 = fe->xyz + 3 * (size_t)v[1], *x2 = fe->xyz + 3 * (size_t)v[2],
                 *x3 = fe->xyz + 3 * (size_t)v[3];
    double d02[3], d13[3], area[3], centre[3], radial[3];
    avm_sub3(x2, x0, d02);
    avm_sub3(x3, x1, d13);
    avm_cross3(d02, d13, area);
    for (int k = 0; k < 3; ++k) centre[k] = 0.25 * (x0[k] + x1[k] + x2[k] + x3[k]) - c_in[k];
    double h = avm_dot3(centre, axis);
    for (int k = 0; k < 3; ++k) radial[k] = centre[k] - h * axis[k];
    avm_normalize3(radial);
    score += avm_dot3(area, axis) + avm_dot3(area, radial);
  }
  return score >= 0.0 ? 1 : -1;
}
