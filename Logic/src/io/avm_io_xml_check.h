/* Private pre-checks of VTK XML (.vtp .vtu) files, run before VTK's readers see them. C++17,
 * not installed (implementation: avm_io_xml_check.cxx); used by avm_io_surface.cxx and avm_io_quadmesh.cxx. (Legacy .vtk files are
 * not pre-checked but parsed by the library itself: avm_vtk_legacy.h.)
 *
 * VTK's readers allocate what a file's header says before reading the data: the Piece's
 * NumberOfPoints / NumberOfCells, an array's NumberOfTuples x NumberOfComponents, the
 * block count and block sizes of a compressed data block, the size word of a binary
 * block, the last value of a cell offsets array (the connectivity length). A corrupt
 * number there asks for terabytes (found by fuzz_quadmesh: a block count of 6e12). So each
 * of these is read here first and refused when it exceeds the context's AvmLimits (with
 * AVM_ERR_LIMIT, naming the limit to raise) or the bytes the file holds (AVM_ERR_FORMAT).
 * The scan is deliberately simple (tags and attributes, no full XML parser): it refuses
 * nothing a VTK writer produces, and anything it cannot follow is left to VTK, whose
 * allocations are then bounded by the sizes checked here. */
#ifndef AVM_IO_XML_CHECK_H
#define AVM_IO_XML_CHECK_H

#include "avm/avm_core.h"

namespace avm_vtk {

// Checks the VTK XML file at path against the context's AvmLimits and its own size: AVM_OK
// when VTK may read it; AVM_ERR_LIMIT (naming the limit to raise) or AVM_ERR_FORMAT (naming
// the array and the fault) otherwise, AVM_ERR_IO when it cannot be read. Files larger than
// avm_mesh_file_byte_cap are refused (AVM_ERR_LIMIT) before they are read, as by the legacy
// .vtk and PLY parsers.
AvmStatus check_vtk_xml(AvmContext* ctx, const char* path);

}  // namespace avm_vtk

#endif
