/* Private (C++, not installed): legacy .vtk files read into VTK datasets by the library's own
 * parser (avm_vtk_legacy.c), never by VTK's legacy readers. Used by avm_io_surface.cxx and
 * avm_io_quadmesh.cxx. */
#ifndef AVM_VTK_LEGACY_IO_H
#define AVM_VTK_LEGACY_IO_H

#include "avm_internal.h"

#include <vtkDataSet.h>
#include <vtkSmartPointer.h>

namespace avm_vtk {

// Reads path (accept: AVM_LEGACY_POLYDATA and/or AVM_LEGACY_UNSTRUCTURED_GRID) into out: a
// vtkPolyData or a vtkUnstructuredGrid with its FIELD, POINT_DATA and CELL_DATA arrays. On
// failure the context holds a message naming the file, the line and the fault.
AvmStatus read_legacy_dataset(AvmContext* ctx, const char* path, int accept, vtkSmartPointer<vtkDataSet>& out);

}  // namespace avm_vtk

#endif
