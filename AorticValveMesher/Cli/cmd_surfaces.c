/* avm surfaces: a segmentation (label map or 3D Slicer .seg.nrrd) -> wall.vtp and
 * leaflet{0,1,2}.vtp, the four surfaces avm fit takes. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "avm/avm_io.h"
#include "avm/avm_markups.h"
#include "avm/avm_surfaces.h"
#include "avm_cli.h"

static const char* const kOptions[] = {"labels=", "out=", "map=", "cut=", "cut-curves=", "closing=",
                                       "wall-triangles=", "leaflet-triangles=", "smoothing=", "report=",
                                       "quiet", "help", NULL};

static void print_help(void) {
  printf(
      "usage: avm surfaces --labels SEG --out CASE [options]\n\n"
      "Turns a segmentation into the four surfaces avm fit takes: CASE/wall.vtp (the lumen\n"
      "boundary of the root, an open tube cut at both ends) and CASE/leaflet{0,1,2}.vtp (the\n"
      "open mid-surface of each leaflet's slab). SEG is a label map (.nii/.nii.gz, .nrrd,\n"
      ".mha/.mhd) or a 3D Slicer segmentation (.seg.nrrd, one or several layers), whose\n"
      "segments are matched by name (wall/root/aorta; leaflet/cusp, ordered by the number\n"
      "in their names or their order in the file). Repairs (islands dropped, holes closed)\n"
      "are reported. Nothing is written unless all four surfaces are made.\n\n"
      "  --labels SEG          the segmentation                                   required\n"
      "  --out CASE            output folder (created when missing)               required\n"
      "  --map M               wall=1,leaflet0=2,leaflet1=3,leaflet2=4 (the default, the\n"
      "                        labels avm synth writes); for a .seg.nrrd a value is a\n"
      "                        segment's name, ID or number\n"
      "  --cut PX,PY,PZ,NX,NY,NZ   a plane cutting the wall (LPS mm; keeps the side the\n"
      "                        normal points to); give it once per end. Ends without a\n"
      "                        plane are cut where the labelled root stops closing round\n"
      "  --cut-curves DIR      cut at the planes of DIR/wall_inflow.mrk.json and\n"
      "                        DIR/wall_outflow.mrk.json (the rims annotated for the fit)\n"
      "  --closing MM          close holes in the wall label (ostia) with a ball of this\n"
      "                        radius, 0..10 (default 3)\n"
      "  --wall-triangles N    decimation target of the wall (default 40000; 0: none)\n"
      "  --leaflet-triangles N decimation target of each leaflet (default 8000; 0: none)\n"
      "  --smoothing N         windowed-sinc iterations, 0..200 (default 20)\n"
      "  --report F            also write the report as JSON\n"
      "  --quiet               no progress bar\n"
      "Exit codes: 0 done, 1 bad or unusable segmentation or write failure, 2 bad command line.\n");
}

static int parse_plane(const char* text, AvmCutPlane* pl) {
  double v[6];
  char* end = NULL;
  const char* p = text;
  for (int k = 0; k < 6; ++k) {
    v[k] = strtod(p, &end);
    if (end == p || !isfinite(v[k])) return 0;
    p = end;
    if (k < 5) {
      if (*p != ',') return 0;
      ++p;
    }
  }
  if (*p) return 0;
  double len = sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5]);
  if (!(len > 0)) return 0;
  for (int k = 0; k < 3; ++k) pl->point[k] = v[k], pl->normal[k] = v[3 + k] / len;
  return 1;
}

/* A rim curve's points (xyz triples, malloc'ed; the caller frees), NULL on failure. */
static double* read_rim(AvmContext* ctx, const char* path, size_t* n) {
  AvmPolyline* pl = NULL;
  if (avm_markups_read_curve(ctx, path, &pl) != AVM_OK) return NULL;
  *n = avm_polyline_point_count(pl);
  double* x = malloc(3 * (*n ? *n : 1) * sizeof *x);
  if (x) memcpy(x, avm_polyline_points(pl), 3 * *n * sizeof *x);
  else avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  avm_polyline_destroy(pl);
  return x;
}

/* The two cut planes from DIR/wall_inflow.mrk.json and DIR/wall_outflow.mrk.json; a failure's
 * message names the file. */
static int rim_planes(AvmContext* ctx, const char* dir, AvmCutPlane planes[2]) {
  char path[2][4096];
  snprintf(path[0], sizeof path[0], "%s/wall_inflow.mrk.json", dir);
  snprintf(path[1], sizeof path[1], "%s/wall_outflow.mrk.json", dir);
  size_t n[2] = {0, 0};
  double* x[2] = {NULL, NULL};
  int ok = (x[0] = read_rim(ctx, path[0], &n[0])) != NULL && (x[1] = read_rim(ctx, path[1], &n[1])) != NULL;
  if (ok && avm_surfaces_cut_planes_from_rims(ctx, n[0], x[0], n[1], x[1], planes) != AVM_OK) {
    char why[512];
    snprintf(why, sizeof why, "%s", avm_context_message(ctx));
    avm_fail(ctx, avm_context_status(ctx), "%s: %s", path[strncmp(why, "outflow", 7) == 0 ? 1 : 0], why);
    ok = 0;
  }
  free(x[0]);
  free(x[1]);
  return ok;
}

static int cli_progress(void* user, double fraction, const char* stage) {
  AvmProgressBar* bar = (AvmProgressBar*)user;
  if (bar) avm_progress_update(bar, fraction, stage);
  return 0;
}

/* Write the four surfaces into a fresh folder beside them, then move them into place. */
static int write_all(AvmContext* ctx, const char* out_dir, AvmSurface* const surf[4]) {
  char tmp[4096];
  snprintf(tmp, sizeof tmp, "%s/.avm-surfaces-%ld", out_dir, (long)getpid());
  if (mkdir(tmp, 0755) != 0 && errno != EEXIST) {
    avm_fail(ctx, AVM_ERR_IO, "%s: cannot create a temporary folder: %s", out_dir, strerror(errno));
    return 0;
  }
  char paths[4][4200];
  int ok = 1;
  for (int s = 0; s < 4 && ok; ++s) {
    snprintf(paths[s], sizeof paths[s], "%s/%s.vtp", tmp, avm_seg_structure_name(s));
    ok = avm_surface_write(ctx, surf[s], paths[s]) == AVM_OK;
  }
  for (int s = 0; s < 4 && ok; ++s) {
    char dest[4200];
    snprintf(dest, sizeof dest, "%s/%s.vtp", out_dir, avm_seg_structure_name(s));
    if (rename(paths[s], dest) != 0) {
      avm_fail(ctx, AVM_ERR_IO, "%s: cannot move into place: %s", dest, strerror(errno));
      ok = 0;
    }
  }
  for (int s = 0; s < 4; ++s) unlink(paths[s]);
  rmdir(tmp);
  return ok;
}

int avm_cmd_surfaces(int argc, char** argv) {
  if (avm_cli_flag(argc, argv, "help")) {
    print_help();
    return AVM_EXIT_OK;
  }
  if (!avm_cli_check_options("surfaces", argc, argv, kOptions)) return AVM_EXIT_USAGE;
  const char* labels = avm_cli_option(argc, argv, "labels", NULL);
  const char* out_dir = avm_cli_option(argc, argv, "out", NULL);
  if (!labels) return avm_cli_usage_error("surfaces", "--labels is required");
  if (!out_dir) return avm_cli_usage_error("surfaces", "--out is required");
  AvmSurfacesParams params;
  avm_surfaces_params_default(&params);
  long v;
  double d;
  const char* t;
  if ((t = avm_cli_option(argc, argv, "closing", NULL))) {
    if (!avm_cli_parse_double("surfaces", "closing", t, 0.0, 10.0, &d)) return AVM_EXIT_USAGE;
    params.wall_closing_mm = d;
  }
  if ((t = avm_cli_option(argc, argv, "wall-triangles", NULL))) {
    if (!avm_cli_parse_int("surfaces", "wall-triangles", t, 0, 10000000, &v)) return AVM_EXIT_USAGE;
    params.wall_target_triangles = (int)v;
  }
  if ((t = avm_cli_option(argc, argv, "leaflet-triangles", NULL))) {
    if (!avm_cli_parse_int("surfaces", "leaflet-triangles", t, 0, 10000000, &v)) return AVM_EXIT_USAGE;
    params.leaflet_target_triangles = (int)v;
  }
  if ((t = avm_cli_option(argc, argv, "smoothing", NULL))) {
    if (!avm_cli_parse_int("surfaces", "smoothing", t, 0, 200, &v)) return AVM_EXIT_USAGE;
    params.smoothing_iterations = (int)v;
  }
  for (int i = 1; i < argc; ++i) { /* --cut may be given twice */
    const char* value = NULL;
    if (strcmp(argv[i], "--cut") == 0 && i + 1 < argc) value = argv[++i];
    else if (strncmp(argv[i], "--cut=", 6) == 0) value = argv[i] + 6;
    else continue;
    if (params.n_planes == 2) return avm_cli_usage_error("surfaces", "--cut is given more than twice");
    if (!parse_plane(value, &params.planes[params.n_planes]))
      return avm_cli_usage_error("surfaces", "--cut '%s' is not six numbers PX,PY,PZ,NX,NY,NZ with a non-zero normal", value);
    params.n_planes++;
  }
  AvmSegMap map;
  avm_seg_map_default(&map);
  AvmContext* ctx = avm_cli_context_create();
  int rc = AVM_EXIT_OK;
  const char* map_text = avm_cli_option(argc, argv, "map", NULL);
  if (map_text && avm_seg_map_parse(ctx, map_text, &map) != AVM_OK) {
    rc = avm_cli_usage_error("surfaces", "--map: %s", avm_context_message(ctx));
    avm_context_destroy(ctx);
    return rc;
  }
  const char* curves = avm_cli_option(argc, argv, "cut-curves", NULL);
  if (curves) {
    if (params.n_planes) {
      avm_context_destroy(ctx);
      return avm_cli_usage_error("surfaces", "--cut and --cut-curves exclude each other");
    }
    if (!rim_planes(ctx, curves, params.planes)) {
      rc = avm_cli_report("surfaces", ctx);
      avm_context_destroy(ctx);
      return rc;
    }
    params.n_planes = 2;
  }
  AvmProgressBar bar;
  int quiet = avm_cli_flag(argc, argv, "quiet");
  if (!quiet) {
    avm_progress_begin(&bar, "avm surfaces");
    params.progress = cli_progress;
    params.progress_user = &bar;
  }
  AvmSegmentation* seg = NULL;
  AvmSurface* surf[4] = {NULL, NULL, NULL, NULL};
  AvmSurfacesReport report;
  const char* report_path = avm_cli_option(argc, argv, "report", NULL);
  if (avm_segmentation_read(ctx, labels, &map, &seg) != AVM_OK) {
    rc = avm_cli_report("surfaces", ctx);
  } else if (avm_surfaces_extract(ctx, seg, &params, surf, &report) != AVM_OK) {
    fprintf(stderr, "avm surfaces: error: %s: %s\n", labels, avm_context_message(ctx));
    rc = AVM_EXIT_FAILURE;
  } else if (avm_cli_mkdirs(out_dir) != 0) {
    fprintf(stderr, "avm surfaces: error: %s: cannot create the folder: %s\n", out_dir, strerror(errno));
    rc = AVM_EXIT_FAILURE;
  } else if (!write_all(ctx, out_dir, surf)) {
    rc = avm_cli_report("surfaces", ctx);
  }
  if (!quiet) avm_progress_end(&bar, rc == AVM_EXIT_OK ? "done" : "failed");
  if (rc == AVM_EXIT_OK) {
    printf("%s -> %s (%.1f s)\n", labels, out_dir, report.seconds);
    printf("%-9s %-44s %9s %8s %8s %6s %6s %8s %6s %9s\n", "surface", "from", "voxels", "islands", "filled", "holes",
           "pieces", "tris", "loops", "area_mm2");
    for (int s = 0; s < 4; ++s) {
      const AvmSurfaceReport* r = &report.structure[s];
      printf("%-9s %-44.44s %9zu %3zu/%-4zu %8zu %6zu %6zu %8zu %6zu %9.1f\n", avm_seg_structure_name(s),
             avm_segmentation_source(seg, s), r->voxels, r->islands_removed, r->island_voxels, r->voxels_filled,
             r->surface_holes_filled, r->pieces_removed, r->triangles, r->boundary_loops, r->area_mm2);
    }
    for (int s = 1; s < 4; ++s)
      printf("%s: chord across the slab %.2f mm (median), %.0f%% of its surface paired\n", avm_seg_structure_name(s),
             report.structure[s].thickness_mm, 100.0 * report.structure[s].paired_fraction);
    for (int k = 0; k < 2; ++k)
      printf("wall cut %d: point (%.2f, %.2f, %.2f) normal (%.3f, %.3f, %.3f)%s\n", k + 1, report.planes[k].point[0],
             report.planes[k].point[1], report.planes[k].point[2], report.planes[k].normal[0],
             report.planes[k].normal[1], report.planes[k].normal[2],
             (k == 0 ? report.planes_found >= 1 && (params.n_planes == 0 || params.n_planes == 1)
                     : report.planes_found >= 1 && params.n_planes < 2)
                 ? " (where the labelled root ends)"
                 : "");
    if (report_path) {
      char* json = avm_surfaces_report_json(&report, seg);
      if (!json || avm_write_file_atomic(ctx, report_path, json, strlen(json)) != AVM_OK) {
        if (!json) fprintf(stderr, "avm surfaces: error: out of memory\n");
        else avm_cli_report("surfaces", ctx);
        rc = AVM_EXIT_FAILURE;
      }
      free(json);
    }
  }
  for (int s = 0; s < 4; ++s) avm_surface_destroy(surf[s]);
  avm_segmentation_destroy(seg);
  avm_context_destroy(ctx);
  return rc;
}
