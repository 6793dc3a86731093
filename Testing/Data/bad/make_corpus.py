#!/usr/bin/python3
"""Writes the hand-made files of the bad-input corpus (Testing/Data/bad/<kind>/).

The files are committed; this script documents exactly how each was made and can
regenerate them (python3 make_corpus.py). Only the standard library is used: the point
is to write headers that lie, which no well-behaved writer library would produce.
Files cut from real outputs (a truncated template, a corrupted zlib block) are made from
Resources/Templates/avm_template_default.vtp.
"""
import gzip
import json
import os
import struct
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))


def put(kind, name, data):
    d = os.path.join(HERE, kind)
    os.makedirs(os.path.dirname(os.path.join(d, name)), exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


# ------------------------------------------------------------------ surfaces
def stl_binary(tris, count=None, header=b"avm bad corpus"):
    out = header.ljust(80, b" ") + struct.pack("<I", len(tris) if count is None else count)
    for t in tris:
        out += struct.pack("<3f", 0, 0, 1)
        for v in t:
            out += struct.pack("<3f", *v)
        out += b"\0\0"
    return out


TRI = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
TRI2 = [(1, 0, 0), (1, 1, 0), (0, 1, 0)]


def surfaces():
    put("surface", "stl_empty_file.stl", b"")
    put("surface", "stl_binary_truncated.stl", stl_binary([TRI, TRI2], count=100))
    put("surface", "stl_binary_count_4e9.stl", stl_binary([TRI], count=0xFFFFFFFF))
    put("surface", "stl_binary_zero_triangles.stl", stl_binary([], count=0))
    put("surface", "stl_binary_nan_vertex.stl", stl_binary([[(float("nan"), 0, 0), (1, 0, 0), (0, 1, 0)], TRI2]))
    put("surface", "stl_header_only_40_bytes.stl", b"\x01" * 40)
    put("surface", "stl_ascii_truncated.stl",
        "solid cut\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0")
    put("surface", "stl_ascii_bad_number.stl",
        "solid bad\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex one 0 0\n"
        "   vertex 0 1 0\n  endloop\n endfacet\nendsolid bad\n")
    put("surface", "stl_ascii_no_facets.stl", "solid nothing\nendsolid nothing\n")
    put("surface", "obj_no_faces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    put("surface", "obj_face_index_out_of_range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\n")
    put("surface", "obj_negative_index_out_of_range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -7\n")
    put("surface", "obj_nan_vertex.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    put("surface", "obj_binary_garbage.obj", bytes((i * 37 + 11) % 256 for i in range(600)))
    put("surface", "obj_empty_file.obj", b"")
    put("surface", "ply_no_end_header.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n")
    put("surface", "ply_bad_vertex_count.ply",
        "ply\nformat ascii 1.0\nelement vertex three\nproperty float x\nproperty float y\nproperty float z\n"
        "end_header\n0 0 0\n")
    ply_head = ("ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\nproperty float y\n"
                "property float z\nelement face 50\nproperty list uchar int vertex_indices\nend_header\n")
    put("surface", "ply_binary_truncated.ply", ply_head.encode() + struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0))
    put("surface", "ply_face_index_out_of_range.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n")
    put("surface", "ply_vertex_count_4e9.ply",
        "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n")
    put("surface", "ply_not_a_ply.ply", "this is not a PLY file\n")
    put("surface", "vtk_empty_file.vtk", b"")
    put("surface", "vtk_bad_magic.vtk", "# not vtk\nhello\nASCII\nDATASET POLYDATA\n")
    put("surface", "vtk_points_truncated.vtk",
        "# vtk DataFile Version 3.0\ncut\nASCII\nDATASET POLYDATA\nPOINTS 100 float\n0 0 0 1 0 0\n")
    put("surface", "vtk_polygon_index_out_of_range.vtk",
        "# vtk DataFile Version 3.0\nbad ids\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\n"
        "POLYGONS 1 4\n3 0 1 50\n")
    put("surface", "vtk_not_polydata.vtk",
        "# vtk DataFile Version 3.0\nimage\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 1\n"
        "ORIGIN 0 0 0\nSPACING 1 1 1\nPOINT_DATA 4\nSCALARS s float 1\nLOOKUP_TABLE default\n0 1 2 3\n")
    put("surface", "vtk_binary_truncated.vtk",
        b"# vtk DataFile Version 3.0\ncut binary\nBINARY\nDATASET POLYDATA\nPOINTS 1000 float\n"
        + struct.pack(">6f", 0, 0, 0, 1, 0, 0))
    put("surface", "vtk_polygons_only_lines.vtk",
        "# vtk DataFile Version 3.0\nlines\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\n"
        "LINES 1 4\n3 0 1 2\n")
    put("surface", "vtp_bad_xml.vtp",
        '<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian">\n'
        '<PolyData><Piece NumberOfPoints="3" NumberOfPolys="1">\n<Points><DataArray type="Float32" '
        'NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0\n')
    vtp_head = ('<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" '
                'header_type="UInt32">\n<PolyData>\n<Piece NumberOfPoints="%d" NumberOfVerts="0" NumberOfLines="0" '
                'NumberOfStrips="0" NumberOfPolys="1">\n')
    vtp_tail = '</Piece>\n</PolyData>\n</VTKFile>\n'
    polys_ok = ('<Polys>\n<DataArray type="Int32" Name="connectivity" format="ascii">0 1 2</DataArray>\n'
                '<DataArray type="Int32" Name="offsets" format="ascii">3</DataArray>\n</Polys>\n')
    put("surface", "vtp_bad_base64.vtp",
        vtp_head % 3 + '<Points>\n<DataArray type="Float32" NumberOfComponents="3" format="binary">'
        '!!!not*base64@@@</DataArray>\n</Points>\n' + polys_ok + vtp_tail)
    put("surface", "vtp_points_array_too_short.vtp",
        vtp_head % 10 + '<Points>\n<DataArray type="Float32" NumberOfComponents="3" format="ascii">'
        '0 0 0 1 0 0</DataArray>\n</Points>\n' + polys_ok + vtp_tail)
    put("surface", "vtp_connectivity_out_of_range.vtp",
        vtp_head % 3 + '<Points>\n<DataArray type="Float32" NumberOfComponents="3" format="ascii">'
        '0 0 0 1 0 0 0 1 0</DataArray>\n</Points>\n<Polys>\n<DataArray type="Int32" Name="connectivity" '
        'format="ascii">0 1 9</DataArray>\n<DataArray type="Int32" Name="offsets" format="ascii">3</DataArray>\n'
        '</Polys>\n' + vtp_tail)
    put("surface", "vtp_offsets_beyond_connectivity.vtp",
        vtp_head % 3 + '<Points>\n<DataArray type="Float32" NumberOfComponents="3" format="ascii">'
        '0 0 0 1 0 0 0 1 0</DataArray>\n</Points>\n<Polys>\n<DataArray type="Int32" Name="connectivity" '
        'format="ascii">0 1 2</DataArray>\n<DataArray type="Int32" Name="offsets" format="ascii">30</DataArray>\n'
        '</Polys>\n' + vtp_tail)
    put("surface", "vtp_nan_point.vtp",
        vtp_head % 3 + '<Points>\n<DataArray type="Float32" NumberOfComponents="3" format="ascii">'
        'nan 0 0 1 0 0 0 1 0</DataArray>\n</Points>\n' + polys_ok + vtp_tail)
    put("surface", "vtp_html_page.vtp", "<html><body>404 not found</body></html>\n")
    put("surface", "vtp_wrong_dataset_type.vtp",
        '<?xml version="1.0"?>\n<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian">\n'
        '<ImageData WholeExtent="0 1 0 1 0 0" Origin="0 0 0" Spacing="1 1 1"><Piece Extent="0 1 0 1 0 0">'
        '</Piece></ImageData></VTKFile>\n')


# ------------------------------------------------------------------ quad meshes / templates
def legacy_quads(points, quads, comps=None, field=None, point_data=None, cell_type="POLYGONS"):
    s = "# vtk DataFile Version 3.0\navm bad corpus\nASCII\nDATASET POLYDATA\n"
    if field:
        s += "FIELD FieldData %d\n" % len(field)
        for name, kind, values in field:
            if kind == "string":
                s += "%s 1 %d string\n%s\n" % (name, len(values), "\n".join(values))
            else:
                s += "%s 1 %d int\n%s\n" % (name, len(values), " ".join(str(v) for v in values))
    s += "POINTS %d double\n" % len(points)
    s += "\n".join(" ".join(repr(float(c)) for c in p) for p in points) + "\n"
    width = len(quads[0])
    s += "%s %d %d\n" % (cell_type, len(quads), len(quads) * (width + 1))
    s += "\n".join("%d %s" % (width, " ".join(str(i) for i in q)) for q in quads) + "\n"
    if comps is not None:
        s += "CELL_DATA %d\nSCALARS ComponentId int 1\nLOOKUP_TABLE default\n%s\n" % (
            len(quads), " ".join(str(c) for c in comps))
    if point_data is not None:
        name, values = point_data
        s += "POINT_DATA %d\nSCALARS %s int 1\nLOOKUP_TABLE default\n%s\n" % (
            len(points), name, " ".join(str(v) for v in values))
    return s


def four_component_mesh():
    """One 2x1-quad strip per component (wall, leaflet0..2), 6 nodes each, none shared."""
    pts, quads, comps = [], [], []
    for c in range(4):
        base = len(pts)
        for j in range(2):
            for i in range(3):
                pts.append((10.0 * c + i, float(j), 0.0))
        quads += [(base + 0, base + 1, base + 4, base + 3), (base + 1, base + 2, base + 5, base + 4)]
        comps += [c, c]
    return pts, quads, comps


def meshes():
    pts, quads, comps = four_component_mesh()
    put("mesh", "template_no_node_sets.vtk", legacy_quads(pts, quads, comps))
    sets = ["wall_inflow", "wall_outflow"] + ["leaflet%d_attachment" % k for k in range(3)] + \
           ["leaflet%d_free_edge" % k for k in range(3)]
    ids, offsets = [], [0]
    for k, _ in enumerate(sets):
        c = 0 if k < 2 else (k - 2) % 3 + 1
        ids += [6 * c + 0, 6 * c + 1, 6 * c + 2]
        offsets.append(len(ids))
    put("mesh", "template_no_landmarks.vtk", legacy_quads(pts, quads, comps, field=[
        ("NodeSetNames", "string", sets), ("NodeSetOffsets", "int", offsets), ("NodeSetIds", "int", ids)]))
    put("mesh", "mesh_node_set_names_without_ids.vtk",
        legacy_quads(pts, quads, comps, field=[("NodeSetNames", "string", sets)]))
    put("mesh", "mesh_node_set_ids_out_of_range.vtk", legacy_quads(pts, quads, comps, field=[
        ("NodeSetNames", "string", ["wall_inflow"]), ("NodeSetOffsets", "int", [0, 2]),
        ("NodeSetIds", "int", [0, 9999])]))
    put("mesh", "mesh_node_set_offsets_decrease.vtk", legacy_quads(pts, quads, comps, field=[
        ("NodeSetNames", "string", ["a", "b"]), ("NodeSetOffsets", "int", [0, 3, 2]),
        ("NodeSetIds", "int", [0, 1])]))
    put("mesh", "mesh_landmark_node_out_of_range.vtk", legacy_quads(pts, quads, comps, field=[
        ("LandmarkNames", "string", ["H0"]), ("LandmarkNodeIds", "int", [123456])]))
    put("mesh", "mesh_triangles_not_quads.vtk", legacy_quads(pts, [q[:3] for q in quads], comps))
    put("mesh", "mesh_component_id_out_of_range.vtk", legacy_quads(pts, quads, [0, 0, 1, 1, 2, 2, 3, 7]))
    put("mesh", "mesh_node_ids_reordered.vtk",
        legacy_quads(pts, quads, comps, point_data=("NodeId", list(reversed(range(len(pts)))))))
    put("mesh", "mesh_quad_index_out_of_range.vtk", legacy_quads(pts, quads[:-1] + [(0, 1, 2, 500)], comps))
    put("mesh", "mesh_nan_point.vtk", legacy_quads([(float("nan"), 0, 0)] + pts[1:], quads, comps)
        .replace("nan", "nan"))
    with open(os.path.join(ROOT, "Resources", "Templates", "avm_template_default.vtp"), "rb") as f:
        good = f.read()
    put("mesh", "template_truncated.vtp", good[:4000])
    body = good.find(b"<AppendedData encoding=\"raw\">")
    corrupt = bytearray(good[:body + 6000])
    for i in range(body + 400, body + 6000, 7):  # scribble over the first compressed blocks
        corrupt[i] ^= 0x5A
    corrupt += good[-200:]  # keep the closing tags so the XML itself is whole
    put("mesh", "template_corrupt_zlib.vtp", bytes(corrupt))
    put("mesh", "mesh_empty_file.vtp", b"")
    put("mesh", "mesh_unstructured_hexahedra.vtu",
        '<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian">\n'
        '<UnstructuredGrid><Piece NumberOfPoints="8" NumberOfCells="1">\n<Points><DataArray type="Float32" '
        'NumberOfComponents="3" format="ascii">0 0 0 1 0 0 1 1 0 0 1 0 0 0 1 1 0 1 1 1 1 0 1 1</DataArray>'
        '</Points>\n<Cells><DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3 4 5 6 7</DataArray>'
        '<DataArray type="Int32" Name="offsets" format="ascii">8</DataArray><DataArray type="UInt8" Name="types" '
        'format="ascii">12</DataArray></Cells>\n</Piece></UnstructuredGrid></VTKFile>\n')


# ------------------------------------------------------------------ volumes
def nifti(dims, pixdim=(1, 1, 1), datatype=4, bitpix=16, sizeof_hdr=348, data=None, vox_offset=352.0,
          magic=b"n+1\0", ndim=None):
    dim = [ndim if ndim is not None else len(dims)] + list(dims) + [1] * (7 - len(dims))
    h = bytearray(348)
    struct.pack_into("<i", h, 0, sizeof_hdr)
    struct.pack_into("<8h", h, 40, *dim)
    struct.pack_into("<hh", h, 70, datatype, bitpix)
    struct.pack_into("<8f", h, 76, 1.0, *(list(pixdim) + [1.0] * (7 - len(pixdim))))
    struct.pack_into("<f", h, 108, vox_offset)
    struct.pack_into("<ff", h, 112, 1.0, 0.0)
    struct.pack_into("<B", h, 123, 10)  # xyzt_units: mm, s
    struct.pack_into("<hh", h, 252, 1, 0)  # qform_code scanner, sform_code 0
    h[344:348] = magic
    if data is None:
        n = 1
        for d in dims:
            n *= d
        data = b"\0" * (n * bitpix // 8)
    return bytes(h) + b"\0\0\0\0" + data


def volumes():
    put("volume", "nifti_dims_bigger_than_data.nii", nifti((64, 64, 64), data=b"\0" * 512))
    put("volume", "nifti_absurd_dims.nii", nifti((32767, 32767, 32767), data=b"\0" * 64))
    put("volume", "nifti_negative_dim.nii", nifti((4, -4, 4), data=b"\0" * 128))
    put("volume", "nifti_zero_dim.nii", nifti((4, 0, 4), data=b""))
    put("volume", "nifti_negative_pixdim.nii", nifti((4, 4, 4), pixdim=(1, -2, 1)))
    put("volume", "nifti_zero_pixdim.nii", nifti((4, 4, 4), pixdim=(1, 0, 1)))
    put("volume", "nifti_bad_sizeof_hdr.nii", nifti((4, 4, 4), sizeof_hdr=1234))
    put("volume", "nifti_bad_magic.nii", nifti((4, 4, 4), magic=b"xyz\0"))
    put("volume", "nifti_4d_time_series.nii", nifti((4, 4, 4, 3)))
    put("volume", "nifti_ndim_9.nii", nifti((4, 4, 4), ndim=9))
    put("volume", "nifti_unknown_datatype.nii", nifti((4, 4, 4), datatype=999, bitpix=16))
    put("volume", "nifti_vox_offset_past_end.nii", nifti((4, 4, 4), vox_offset=1.0e6))
    put("volume", "nifti_header_truncated.nii", nifti((4, 4, 4))[:200])
    put("volume", "nifti_gz_corrupt.nii.gz", gzip.compress(nifti((4, 4, 4)))[:60] + b"\xde\xad\xbe\xef" * 8)
    put("volume", "nrrd_missing_data_file.nhdr",
        "NRRD0004\ntype: short\ndimension: 3\nsizes: 4 4 4\nspace: left-posterior-superior\n"
        "space directions: (1,0,0) (0,1,0) (0,0,1)\nspace origin: (0,0,0)\nencoding: raw\nendian: little\n"
        "data file: no_such_file.raw\n")
    put("volume", "nrrd_sizes_bigger_than_data.nrrd",
        b"NRRD0004\ntype: short\ndimension: 3\nsizes: 64 64 64\nspace: left-posterior-superior\n"
        b"space directions: (1,0,0) (0,1,0) (0,0,1)\nspace origin: (0,0,0)\nencoding: raw\nendian: little\n\n"
        + b"\0" * 256)
    put("volume", "nrrd_absurd_sizes.nrrd",
        b"NRRD0004\ntype: short\ndimension: 3\nsizes: 100000 100000 100000\nencoding: raw\nendian: little\n\n"
        + b"\0" * 64)
    put("volume", "nrrd_sizes_missing_axis.nrrd",
        b"NRRD0004\ntype: short\ndimension: 3\nsizes: 4 4\nencoding: raw\nendian: little\n\n" + b"\0" * 128)
    put("volume", "nrrd_unknown_encoding.nrrd",
        b"NRRD0004\ntype: short\ndimension: 3\nsizes: 4 4 4\nencoding: rot13\nendian: little\n\n" + b"\0" * 128)
    put("volume", "nrrd_no_magic.nrrd", b"type: short\ndimension: 3\nsizes: 4 4 4\nencoding: raw\n\n" + b"\0" * 128)
    put("volume", "nrrd_gzip_corrupt.nrrd",
        b"NRRD0004\ntype: short\ndimension: 3\nsizes: 4 4 4\nencoding: gzip\nendian: little\n\n" + b"\x1f\x8b\x08garbage")
    put("volume", "mhd_missing_data_file.mhd",
        "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_SHORT\nElementSpacing = 1 1 1\n"
        "ElementDataFile = no_such_file.raw\n")
    put("volume", "mha_dims_bigger_than_data.mha",
        b"ObjectType = Image\nNDims = 3\nDimSize = 64 64 64\nElementType = MET_SHORT\nElementSpacing = 1 1 1\n"
        b"ElementDataFile = LOCAL\n" + b"\0" * 100)


# ------------------------------------------------------------------ DICOM (explicit VR little endian, by hand)
LONG_VR = {b"OB", b"OW", b"OF", b"SQ", b"UT", b"UN"}


def element(group, elem, vr, value):
    if isinstance(value, str):
        value = value.encode()
        if len(value) % 2:
            value += b"\0" if vr == b"UI" else b" "
    if vr in LONG_VR:
        return struct.pack("<HH2sHI", group, elem, vr, 0, len(value)) + value
    return struct.pack("<HH2sH", group, elem, vr, len(value)) + value


def dicom_file(series_uid, instance, z, rows=4, cols=4, pixel_bytes=None):
    ct = "1.2.840.10008.5.1.4.1.1.2"
    sop = "1.2.826.0.1.3680043.9.7433.1.%d.%s" % (instance, series_uid.split(".")[-1])
    ts = "1.2.840.10008.1.2.1"
    meta = element(0x0002, 0x0001, b"OB", b"\0\1") + element(0x0002, 0x0002, b"UI", ct) + \
        element(0x0002, 0x0003, b"UI", sop) + element(0x0002, 0x0010, b"UI", ts)
    out = b"\0" * 128 + b"DICM" + element(0x0002, 0x0000, b"UL", struct.pack("<I", len(meta))) + meta
    pixels = struct.pack("<%dh" % (rows * cols), *[(i * 10 + instance) for i in range(rows * cols)])
    cut = pixel_bytes is not None
    ds = [
        element(0x0008, 0x0016, b"UI", ct), element(0x0008, 0x0018, b"UI", sop),
        element(0x0008, 0x0060, b"CS", "CT"),
        element(0x0020, 0x000D, b"UI", "1.2.826.0.1.3680043.9.7433.2"),
        element(0x0020, 0x000E, b"UI", series_uid),
        element(0x0020, 0x0013, b"IS", str(instance)),
        element(0x0020, 0x0032, b"DS", "0\\0\\%g" % z),
        element(0x0020, 0x0037, b"DS", "1\\0\\0\\0\\1\\0"),
        element(0x0028, 0x0002, b"US", struct.pack("<H", 1)),
        element(0x0028, 0x0004, b"CS", "MONOCHROME2"),
        element(0x0028, 0x0010, b"US", struct.pack("<H", rows)),
        element(0x0028, 0x0011, b"US", struct.pack("<H", cols)),
        element(0x0028, 0x0030, b"DS", "0.5\\0.5"),
        element(0x0028, 0x0100, b"US", struct.pack("<H", 16)),
        element(0x0028, 0x0101, b"US", struct.pack("<H", 16)),
        element(0x0028, 0x0102, b"US", struct.pack("<H", 15)),
        element(0x0028, 0x0103, b"US", struct.pack("<H", 1)),
        element(0x0028, 0x1052, b"DS", "-1024"),
        element(0x0028, 0x1053, b"DS", "1"),
        element(0x7FE0, 0x0010, b"OW", pixels),
    ]
    data = out + b"".join(ds)
    # A truncated file: the pixel data element keeps its length but loses its last bytes.
    return data[:len(data) - len(pixels) + pixel_bytes] if cut else data


def dicom():
    a, b = "1.2.826.0.1.3680043.9.7433.3.1", "1.2.826.0.1.3680043.9.7433.3.2"
    # Two series of the same study in one folder, slices at the same positions.
    for i in range(3):
        put("dicom", "mixed_series_same_positions/a%d.dcm" % i, dicom_file(a, i + 1, 1.0 * i))
        put("dicom", "mixed_series_same_positions/b%d.dcm" % i, dicom_file(b, i + 1, 1.0 * i))
    # Two series interleaved: A at z = 0, 2, 4 and B at z = 1, 3, 5 (a uniform step if mixed!).
    for i in range(3):
        put("dicom", "mixed_series_interleaved/a%d.dcm" % i, dicom_file(a, i + 1, 2.0 * i))
        put("dicom", "mixed_series_interleaved/b%d.dcm" % i, dicom_file(b, i + 1, 2.0 * i + 1))
    # One series with a slice missing (z = 0, 1, 3).
    for i, z in enumerate((0.0, 1.0, 3.0)):
        put("dicom", "series_missing_slice/s%d.dcm" % i, dicom_file(a, i + 1, z))
    # Not in the corpus: pixel data cut short (dicom_file(..., pixel_bytes=6)) is read without a
    # complaint by vtkDICOMImageReader (see README.md, "not detected").
    put("dicom", "no_dicom_files/notes.txt", "This folder holds no DICOM file.\n")
    put("dicom", "not_dicom_dcm_suffix/s0.dcm", "plain text with a .dcm name\n")
    # A good series (control: the test requires that avm info reads it).
    for i in range(3):
        put("dicom_good", "one_series/s%d.dcm" % i, dicom_file(a, i + 1, 1.0 * i))


# ------------------------------------------------------------------ markups: wrong types
CURVE_HEAD = '{"@schema": "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/' \
             'Resources/Schema/markups-schema-v1.0.3.json#", "markups": [{'


def markup(body):
    return CURVE_HEAD + body + "}]}\n"


def point(label, pos, status='"defined"'):
    return '{"id": "1", "label": %s, "position": %s, "positionStatus": %s}' % (label, pos, status)


def markups():
    pts3 = ", ".join(point('"p%d"' % i, "[%d, 0, 0]" % i) for i in range(3))
    put("markups", "type_is_number.mrk.json", markup('"type": 7, "coordinateSystem": "LPS", "controlPoints": [%s]' % pts3))
    put("markups", "coordinate_system_is_array.mrk.json",
        markup('"type": "Curve", "coordinateSystem": ["LPS"], "controlPoints": [%s]' % pts3))
    put("markups", "control_point_is_number.mrk.json",
        markup('"type": "Curve", "coordinateSystem": "LPS", "controlPoints": [1, 2, 3]'))
    put("markups", "position_is_null.mrk.json",
        markup('"type": "Curve", "coordinateSystem": "LPS", "controlPoints": [%s, %s]' % (
            point('"a"', "null"), point('"b"', "[1, 0, 0]"))))
    put("markups", "position_is_object.mrk.json",
        markup('"type": "Curve", "coordinateSystem": "LPS", "controlPoints": [%s, %s]' % (
            point('"a"', '{"x": 0, "y": 0, "z": 0}'), point('"b"', "[1, 0, 0]"))))
    put("markups", "position_nan_literal.mrk.json",
        markup('"type": "Curve", "coordinateSystem": "LPS", "controlPoints": [%s, %s]' % (
            point('"a"', "[NaN, 0, 0]"), point('"b"', "[1, 0, 0]"))))
    put("markups", "position_status_is_bool.mrk.json",
        markup('"type": "Curve", "coordinateSystem": "LPS", "controlPoints": [%s, %s]' % (
            point('"a"', "[0, 0, 0]", "true"), point('"b"', "[1, 0, 0]", "true"))))
    put("markups", "binary_garbage.mrk.json", bytes((i * 91 + 7) % 256 for i in range(300)))
    # Valid markups files that the fit must refuse (not in markups/: both readers accept them).
    lm = lambda labels: markup('"type": "Fiducial", "coordinateSystem": "LPS", "controlPoints": [%s]' % ", ".join(
        point('"%s"' % l, "[%d, 1, 2]" % i) for i, l in enumerate(labels)))
    put("fit_markups", "landmarks_unknown_labels.mrk.json", lm(["H0", "H1", "H2", "C01", "C12", "X99"]))
    put("fit_markups", "landmarks_lowercase_labels.mrk.json", lm(["h0", "h1", "h2"]))
    put("fit_markups", "curve_one_point_for_wall_inflow.mrk.json",
        markup('"type": "ClosedCurve", "coordinateSystem": "LPS", "controlPoints": [%s]' % point('"p"', "[0,0,0]")))
    put("fit_markups", "curve_degenerate_0p1mm_for_wall_inflow.mrk.json",
        markup('"type": "ClosedCurve", "coordinateSystem": "LPS", "controlPoints": [%s]' % ", ".join(
            point('"p%d"' % i, "[%g, 0, 0]" % (0.03 * i)) for i in range(4))))


# ------------------------------------------------------------------ UNet-GCN weights (safetensors)
def safetensors(header, data, length=None):
    h = json.dumps(header).encode()
    return struct.pack("<Q", len(h) if length is None else length) + h + data


def models():
    f32 = lambda n: struct.pack("<%df" % n, *[0.5] * n)  # noqa: E731
    put("model", "weights_dtype_f64.safetensors",
        safetensors({"block0.in.b": {"dtype": "F64", "shape": [2], "data_offsets": [0, 16]}}, struct.pack("<2d", 1, 2)))
    put("model", "weights_offsets_past_end.safetensors",
        safetensors({"block0.in.b": {"dtype": "F32", "shape": [64], "data_offsets": [0, 256]}}, f32(25)))
    put("model", "weights_header_length_huge.safetensors",
        safetensors({"block0.in.b": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}}, f32(2), length=1 << 62))
    put("model", "weights_tensors_overlap.safetensors",
        safetensors({"block0.in.b": {"dtype": "F32", "shape": [4], "data_offsets": [0, 16]},
                     "block0.out.b": {"dtype": "F32", "shape": [4], "data_offsets": [8, 24]}}, f32(6)))


# ------------------------------------------------------------------ sizes a header declares (issue 8 limits)
def vtp_ascii(n_points, n_polys, points, connectivity, offsets):
    return ('<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian">\n'
            '<PolyData>\n<Piece NumberOfPoints="%s" NumberOfPolys="%s">\n'
            '<Points><DataArray type="Float32" NumberOfComponents="3" format="ascii">%s</DataArray></Points>\n'
            '<Polys><DataArray type="Int32" Name="connectivity" format="ascii">%s</DataArray>\n'
            '<DataArray type="Int32" Name="offsets" format="ascii">%s</DataArray></Polys>\n'
            '</Piece>\n</PolyData>\n</VTKFile>\n' % (n_points, n_polys, points, connectivity, offsets))


def header_sizes():
    """Files whose headers declare sizes that would exhaust memory; each is refused before VTK
    allocates (Logic/src/vtk_xml_check.h, the PLY body walk, the NIfTI raw header check)."""
    tri = "0 0 0 1 0 0 0 1 0"
    put("surface", "limit_vtp_piece_points_2e11.vtp", vtp_ascii("200000000000", 1, tri, "0 1 2", "3"))
    put("surface", "limit_vtp_offsets_last_1e12.vtp", vtp_ascii(3, 1, tri, "0 1 2", "1000000000000"))
    put("surface", "limit_vtk_points_2e11.vtk",
        "# vtk DataFile Version 3.0\navm bad corpus\nASCII\nDATASET POLYDATA\nPOINTS 200000000000 float\n"
        "0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 2\n")
    body = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<I", 0xFFFFFFF0) + struct.pack("<3i", 0, 1, 2)
    put("surface", "limit_ply_face_list_4e9.ply",
        b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        b"property float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n" + body)
    quads = legacy_quads([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [(0, 1, 2, 3)])
    put("mesh", "limit_vtk_field_array_1e11.vtk",
        quads.replace("POINTS 4 double", "FIELD FieldData 1\nNodeSetIds 1 100000000000 int\n0 1 2\nPOINTS 4 double"))
    put("volume", "limit_nifti_dims_over_voxels.nii", nifti((4000, 4000, 4000), data=b""))
    # LZ4 / LZMA-compressed VTP: the last offset is decompressed ahead of VTK as with zlib
    import lzma
    put("surface", "limit_vtp_lz4_offsets_last_1e12.vtp",
        vtp_compressed("vtkLZ4DataCompressor", lz4_literals, 1000000000000))
    put("surface", "limit_vtp_lzma_offsets_last_1e12.vtp",
        vtp_compressed("vtkLZMADataCompressor", lambda raw: lzma.compress(raw, format=lzma.FORMAT_XZ,
                                                                         check=lzma.CHECK_CRC64),
                       1000000000000))


def lz4_literals(data):
    """An LZ4 block of literals only (valid LZ4: LZ4_decompress_safe reads it back)."""
    n = len(data)
    out = bytearray([min(n, 15) << 4])
    if n >= 15:
        r = n - 15
        while r >= 255:
            out.append(255)
            r -= 255
        out.append(r)
    return bytes(out + data)


def vtp_compressed(compressor, compress, offsets_last):
    """A one-triangle binary VTP, each array one compressed block (UInt32 headers)."""
    import base64

    def arr(typ, name, comps, raw):
        c = compress(raw)
        head = struct.pack("<4I", 1, len(raw), len(raw), len(c))
        return ('<DataArray type="%s" Name="%s" NumberOfComponents="%d" format="binary">%s%s</DataArray>\n'
                % (typ, name, comps, base64.b64encode(head).decode(), base64.b64encode(c).decode()))
    return ('<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" '
            'compressor="%s">\n<PolyData>\n<Piece NumberOfPoints="3" NumberOfPolys="1">\n<Points>\n%s</Points>\n'
            '<Polys>\n%s%s</Polys>\n</Piece>\n</PolyData>\n</VTKFile>\n'
            % (compressor, arr("Float32", "Points", 3, struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)),
               arr("Int64", "connectivity", 1, struct.pack("<3q", 0, 1, 2)),
               arr("Int64", "offsets", 1, struct.pack("<q", offsets_last))))


def main():
    surfaces()
    meshes()
    volumes()
    dicom()
    markups()
    models()
    print("corpus written under", HERE)


if __name__ == "__main__":
    sys.exit(main())
