/* 3D Slicer markups JSON (.mrk.json) for boundary curves and landmark points.
 *
 * Follows Slicer's published schema (markups-schema-v1.0.3): a top-level "@schema" and
 * a "markups" array whose entries have "type" (Curve, ClosedCurve, Fiducial),
 * "coordinateSystem" (LPS or RAS), "coordinateUnits" and "controlPoints" with
 * "label" and "position". Reading honours the file's coordinateSystem (RAS positions
 * are converted to LPS by negating x and y, as Slicer does); writing always says LPS.
 * Files written here open in 3D Slicer 5.
 *
 * Reading rules (as Slicer's vtkMRMLMarkupsJsonStorageNode, stricter where it only warns):
 * - "coordinateSystem" absent means LPS (Slicer's default); a value other than LPS or RAS
 *   is refused. "coordinateUnits" must be absent, "mm" or a UCUM code whose value is "mm".
 * - "@schema" may be absent (hand-written files); when present it must name a markups
 *   schema of major version 1 (markups-schema-v1.x.y.json), as Slicer accepts.
 * - Control points whose "positionStatus" is "undefined" or "preview" are skipped (Slicer
 *   writes unplaced points that way); an absent positionStatus means "defined"; any other
 *   value is refused. A defined point needs "position": an array of 3 finite numbers.
 * - Every failure is AVM_ERR_FORMAT (AVM_ERR_LIMIT for limits, AVM_ERR_IO for unreadable
 *   files) with a message that starts with the path (or source) and says what is wrong.
 * - Files are limited to AVM_MARKUPS_MAX_FILE_BYTES or 64 bytes per point of
 *   AvmLimits.max_polyline_points, whichever is more; control points per markup to
 *   AvmLimits.max_polyline_points.
 */
#ifndef AVM_MARKUPS_H
#define AVM_MARKUPS_H

#include "avm_geometry.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Largest .mrk.json file the readers accept (64 MiB: millions of control points). */
#define AVM_MARKUPS_MAX_FILE_BYTES ((size_t)64 * 1024 * 1024)

/* Read the first Curve or ClosedCurve markup of a .mrk.json file as a polyline named after
 * the markup's "name" (or the file's base name). At least 2 control points required.
 * Slicer itself does not write "name" (it names the node after the file), so a missing
 * name is taken from the file name without ".mrk.json", characters outside
 * [A-Za-z0-9_.-] replaced by '_'; an explicit "name" must already obey those rules. */
AVM_API AvmStatus avm_markups_read_curve(AvmContext* ctx, const char* path, AvmPolyline** out);

/* Write a polyline as a Curve (or ClosedCurve when closed) markup in LPS. */
AVM_API AvmStatus avm_markups_write_curve(AvmContext* ctx, const AvmPolyline* polyline, const char* path);

/* Read the points of the first Fiducial (point list) markup as landmarks keyed by label.
 * Duplicate labels, empty labels, labels outside [A-Za-z0-9_.-] (1..63 characters) and
 * non-finite positions are errors. Undefined points are absent from the result, so a
 * list of only unplaced points gives an empty set. Labels are not checked against the
 * valve's names here; see avm_landmarks_require_valve_labels(). */
AVM_API AvmStatus avm_markups_read_landmarks(AvmContext* ctx, const char* path, AvmLandmarks** out);

/* Write landmarks as one Fiducial markup in LPS, one control point per landmark.
 * name (may be NULL or "") becomes the markup's "name"; when given it must obey the
 * [A-Za-z0-9_.-] rules. */
AVM_API AvmStatus avm_markups_write_landmarks(AvmContext* ctx, const AvmLandmarks* landmarks,
                                              const char* name, const char* path);

/* Check that landmarks are the valve's: every label one of H0 H1 H2 C01 C12 C20
 * (avm_valve_landmark_label()) and, unless allow_missing, all six present. Fails with
 * AVM_ERR_FORMAT and a message starting with source (e.g. the file read) that names the
 * unknown label or the missing ones. source may be NULL. */
AVM_API AvmStatus avm_landmarks_require_valve_labels(AvmContext* ctx, const char* source,
                                                     const AvmLandmarks* landmarks, int allow_missing);

/* Parse markups JSON from a buffer (for callers that hold the bytes, and for fuzzing);
 * source names the origin in messages (NULL gives "<buffer>"); the curve's name falls back
 * to source's base name. json need not be NUL-terminated. *curve_out is NULL on failure. */
AVM_API AvmStatus avm_markups_parse_curve(AvmContext* ctx, const char* source, const char* json,
                                          size_t length, AvmPolyline** curve_out);
/* Buffer variant of avm_markups_read_landmarks(); *landmarks_out is NULL on failure. */
AVM_API AvmStatus avm_markups_parse_landmarks(AvmContext* ctx, const char* source, const char* json,
                                              size_t length, AvmLandmarks** landmarks_out);

#ifdef __cplusplus
}
#endif
#endif /* AVM_MARKUPS_H */
