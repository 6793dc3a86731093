// Conversions between the logic library's data (through the plugin table) and VTK objects.
#pragma once

#include <avm/avm_plugin.h>

#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>

namespace avm {

// n xyz triples as new vtkPoints: double precision, or float (what an OpenGL mapper uploads).
// The one place that fills vtkPoints from the logic's (or the annotations') coordinate arrays.
vtkSmartPointer<vtkPoints> pointsFrom(const double* xyz, size_t n, bool asFloat = false);

// A triangle surface as vtkPolyData (points + triangles).
vtkSmartPointer<vtkPolyData> surfaceToPolyData(const AvmPluginApi& api, const AvmSurface* surface);

// A quad mesh as vtkPolyData (quads, cell data "ComponentId").
vtkSmartPointer<vtkPolyData> quadMeshToPolyData(const AvmPluginApi& api, const AvmQuadMesh* mesh);

// Overwrite the points of pd with n xyz triples (n must equal pd's point count) and mark it modified.
void setPolyDataPoints(vtkPolyData* pd, const double* xyz, size_t n);

// A CT volume as vtkImageData in scaled index space (origin 0, the volume's spacing);
// indexToWorld receives the rotation (direction matrix) and translation (origin) that take
// that space to LPS millimetres.
vtkSmartPointer<vtkImageData> volumeToImage(const AvmPluginApi& api, const AvmVolume* volume,
                                            vtkMatrix4x4* indexToWorld);

}  // namespace avm
