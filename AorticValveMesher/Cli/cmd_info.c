/* avm info: read any file the tools accept and describe it (or say why it is unreadable). */
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "avm/avm_io.h"
#include "avm/avm_markups.h"
#include "avm_cli.h"

static int has_suffix(const char* path, const char* suffix) {
  size_t n = strlen(path), m = strlen(suffix);
  return n >= m && strcmp(path + n - m, suffix) == 0;
}

static int describe_markups(AvmContext* ctx, const char* path) {
  AvmPolyline* curve = NULL;
  if (avm_markups_read_curve(ctx, path, &curve) == AVM_OK) {
    printf("%s: %s curve '%s', %zu points, %.2f mm long\n", path, avm_polyline_is_closed(curve) ? "closed" : "open",
           avm_polyline_name(curve), avm_polyline_point_count(curve), avm_polyline_length(curve));
    avm_polyline_destroy(curve);
    return AVM_EXIT_OK;
  }
  if (avm_context_status(ctx) == AVM_ERR_LIMIT) return avm_cli_report("info", ctx); /* a curve, too long */
  AvmLandmarks* marks = NULL;
  if (avm_markups_read_landmarks(ctx, path, &marks) != AVM_OK) return avm_cli_report("info", ctx);
  printf("%s: %zu landmarks\n", path, avm_landmarks_count(marks));
  for (size_t i = 0; i < avm_landmarks_count(marks); ++i) {
    double p[3];
    const char* label = avm_landmarks_get(marks, i, p);
    printf("  %-6s %10.3f %10.3f %10.3f  (LPS mm)\n", label, p[0], p[1], p[2]);
  }
  avm_landmarks_destroy(marks);
  return AVM_EXIT_OK;
}

static int describe_volume(AvmContext* ctx, const char* path) {
  AvmVolume* v = NULL;
  if (avm_volume_read(ctx, path, &v) != AVM_OK) return avm_cli_report("info", ctx);
  int32_t d[3];
  double s[3], o[3];
  avm_volume_dims(v, d);
  avm_volume_spacing(v, s);
  avm_volume_origin(v, o);
  printf("%s: volume %d x %d x %d voxels, spacing %.3f x %.3f x %.3f mm, origin (%.2f, %.2f, %.2f) LPS\n", path, d[0],
         d[1], d[2], s[0], s[1], s[2], o[0], o[1], o[2]);
  avm_volume_destroy(v);
  return AVM_EXIT_OK;
}

static int describe_mesh(AvmContext* ctx, const char* path) {
  AvmQuadMesh* mesh = NULL;
  if (avm_quadmesh_read(ctx, path, &mesh) == AVM_OK) {
    printf("%s: quad mesh, %zu nodes, %zu quads, %zu component grids, %zu node sets, %zu landmarks\n", path,
           avm_quadmesh_point_count(mesh), avm_quadmesh_quad_count(mesh), avm_quadmesh_grid_count(mesh),
           avm_quadmesh_node_set_count(mesh), avm_quadmesh_landmark_count(mesh));
    avm_quadmesh_destroy(mesh);
    return AVM_EXIT_OK;
  }
  AvmSurface* surface = NULL;
  if (avm_surface_read(ctx, path, &surface) != AVM_OK) return avm_cli_report("info", ctx);
  double b[6];
  avm_surface_bounds(surface, b);
  printf("%s: triangle surface, %zu points, %zu triangles, %.1f mm^2, bounds x %.1f..%.1f y %.1f..%.1f z %.1f..%.1f\n",
         path, avm_surface_point_count(surface), avm_surface_triangle_count(surface), avm_surface_area(surface), b[0],
         b[1], b[2], b[3], b[4], b[5]);
  avm_surface_destroy(surface);
  return AVM_EXIT_OK;
}

int avm_cmd_info(int argc, char** argv) {
  if (argc < 2 || avm_cli_flag(argc, argv, "help")) {
    printf("usage: avm info FILE...\n\nDescribes meshes (.vtp .vtk .vtu .stl .obj .ply), volumes (.nii .nii.gz .nrrd\n"
           ".nhdr .mha .mhd, DICOM folders) and Slicer markups (.mrk.json). Exits 1 on the first\n"
           "unreadable file, naming it and the fault.\n");
    return argc < 2 ? AVM_EXIT_USAGE : AVM_EXIT_OK;
  }
  AvmContext* ctx = avm_cli_context_create();
  int rc = AVM_EXIT_OK;
  for (int i = 1; i < argc && rc == AVM_EXIT_OK; ++i) {
    const char* path = argv[i];
    struct stat sb;
    int is_dir = stat(path, &sb) == 0 && S_ISDIR(sb.st_mode);
    if (has_suffix(path, ".mrk.json") || has_suffix(path, ".json"))
      rc = describe_markups(ctx, path);
    else if (is_dir || has_suffix(path, ".nii") || has_suffix(path, ".nii.gz") || has_suffix(path, ".nrrd") ||
             has_suffix(path, ".nhdr") || has_suffix(path, ".mha") || has_suffix(path, ".mhd"))
      rc = describe_volume(ctx, path);
    else
      rc = describe_mesh(ctx, path);
  }
  avm_context_destroy(ctx);
  return rc;
}
