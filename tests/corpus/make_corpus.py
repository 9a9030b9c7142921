#!/usr/bin/env python3
"""Write the hand-made part of the fuzz corpus: nasty scenario, Gmsh and VTK inputs.

Run from the repository root: python3 tests/corpus/make_corpus.py. Files found by the fuzzers
(named crash-*, oom-*, timeout-* or slow-*) are added to the same folders by hand and are not
touched here. tests/inputs/fuzz_corpus.rs replays every file of tests/corpus/{scenario,gmsh,vtk}/.
"""

import os
import struct

ROOT = os.path.dirname(os.path.abspath(__file__))
FIX = os.path.join(ROOT, "..", "fixtures")


def write(kind, name, data):
    os.makedirs(os.path.join(ROOT, kind), exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(ROOT, kind, name), "wb") as f:
        f.write(data)


def fixture(name):
    with open(os.path.join(FIX, name), "rb") as f:
        return f.read()


BEAM = """[mesh]
generator = "beam"
size = [0.1, 0.01, 0.01]
cells = [4, 1, 1]

[material]
young = 1.0e6
poisson = 0.3
density = 1000.0

[fixed]
box = [[0.0, 0.0, 0.0], [0.0, 0.01, 0.01]]

[[tendon]]
points = [[0.0, 0.005, 0.009], [0.05, 0.005, 0.009], [0.1, 0.005, 0.009]]
max_tension = 2.0
"""

TRUNK = """[mesh]
generator = "trunk"
layers = 6
rings = 1

[material]
young = 1.8e7
poisson = 0.45

[[tendon]]
route = { angle_deg = 0.0, base_radius = 0.0091, tip_radius = 0.0037, z_end = 0.185, guides = 8 }
max_tension = 100.0
"""

# ---- scenario
sc = {
    "valid-beam.toml": BEAM,
    "valid-trunk.toml": TRUNK,
    "empty.toml": "",
    "bom.toml": "\ufeff" + BEAM,
    "nested-arrays.toml": "description = " + "[" * 3000 + "]" * 3000 + "\n",
    "nested-inline-tables.toml": "description = " + "{a = " * 2000 + "1" + "}" * 2000 + "\n",
    "deep-dotted-key.toml": "a" + ".a" * 3000 + " = 1\n",
    "deep-table-header.toml": "[" + ".".join(["t"] * 3000) + "]\n",
    "unclosed-multibyte.toml": 'description = "caf\u00e9 \u4e2d\u6587\n[mesh]\n',
    "multibyte-key.toml": BEAM.replace("young", "y\u00f6ung"),
    "huge-layers.toml": TRUNK.replace("layers = 6", "layers = 18446744073709551615"),
    "huge-rings.toml": TRUNK.replace("rings = 1", "rings = 4294967296"),
    "big-but-valid-count.toml": TRUNK.replace("layers = 6", "layers = 55000"),
    "huge-cells.toml": BEAM.replace("cells = [4, 1, 1]", "cells = [4294967296, 4294967296, 2]"),
    "zero-cells.toml": BEAM.replace("cells = [4, 1, 1]", "cells = [0, 1, 1]"),
    "negative-cells.toml": BEAM.replace("cells = [4, 1, 1]", "cells = [-4, 1, 1]"),
    "nan-young.toml": BEAM.replace("young = 1.0e6", "young = nan"),
    "inf-everything.toml": BEAM.replace("0.1, 0.01, 0.01", "inf, inf, inf").replace("1000.0", "inf"),
    "tiny-size.toml": BEAM.replace("0.1, 0.01, 0.01", "1e-300, 1e-300, 1e-300"),
    "huge-size.toml": BEAM.replace("0.1, 0.01, 0.01", "1e300, 1e300, 1e300"),
    "subnormal-size.toml": BEAM.replace("0.1, 0.01, 0.01", "5e-324, 1.0, 1.0"),
    "poisson-half.toml": BEAM.replace("poisson = 0.3", "poisson = 0.5"),
    "inverted-tension.toml": BEAM.replace("max_tension = 2.0", "min_tension = 3.0\nmax_tension = 2.0"),
    "nan-tendon.toml": BEAM.replace("0.05, 0.005, 0.009", "nan, 0.005, 0.009"),
    "one-point-tendon.toml": BEAM.replace(
        "points = [[0.0, 0.005, 0.009], [0.05, 0.005, 0.009], [0.1, 0.005, 0.009]]",
        "points = [[0.0, 0.005, 0.009]]",
    ),
    "empty-tendon-points.toml": BEAM.replace(
        "points = [[0.0, 0.005, 0.009], [0.05, 0.005, 0.009], [0.1, 0.005, 0.009]]", "points = []"
    ),
    "coincident-guides.toml": BEAM.replace("[0.1, 0.005, 0.009]]", "[0.05, 0.005, 0.009]]"),
    "route-guides-max.toml": TRUNK.replace("guides = 8", "guides = 10000"),
    "route-guides-huge.toml": TRUNK.replace("guides = 8", "guides = 18446744073709551615"),
    "route-radius-huge.toml": TRUNK.replace("base_radius = 0.0091", "base_radius = 1e308"),
    "many-tendons.toml": BEAM + "".join(
        "\n[[tendon]]\npoints = [[0.0, 0.005, 0.005], [0.05, 0.005, 0.005]]\nmax_tension = 1.0\n"
        for _ in range(80)
    ),
    "many-point-loads.toml": BEAM + "".join(
        "\n[[loads.point]]\nat = [0.05, 0.005, 0.005]\nforce = [0.0, 0.0, 1.0]\n" for _ in range(80)
    ),
    "fixed-everything.toml": BEAM.replace("[[0.0, 0.0, 0.0], [0.0, 0.01, 0.01]]", "[[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]"),
    "fixed-nothing.toml": BEAM.replace("[[0.0, 0.0, 0.0], [0.0, 0.01, 0.01]]", "[[5.0, 5.0, 5.0], [6.0, 6.0, 6.0]]"),
    "fixed-nan.toml": BEAM.replace("[[0.0, 0.0, 0.0], [0.0, 0.01, 0.01]]", "[[nan, 0.0, 0.0], [0.0, 0.01, 0.01]]"),
    "effector-outside.toml": BEAM + "\n[effector]\npoint = [1.0, 1.0, 1.0]\n",
    "effector-inf.toml": BEAM + "\n[effector]\npoint = [inf, 0.0, 0.0]\n",
    "rays-huge.toml": BEAM + "\n[rays]\nn_z = 18446744073709551615\nn_x = 18446744073709551615\n",
    "rays-zero.toml": BEAM + "\n[rays]\nn_z = 0\nn_x = 0\n",
    "gap-samples-huge.toml": BEAM + "\n[rays]\ngap_samples = 18446744073709551615\n",
    "mesh-file-dev-zero.toml": "[mesh]\nfile = \"/dev/zero\"\n[material]\nyoung = 1.0\npoisson = 0.1\n[fixed]\nbox = [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]\n",
    "generator-and-file.toml": BEAM.replace('generator = "beam"', 'generator = "beam"\nfile = "x.msh"'),
    "integer-overflow.toml": BEAM.replace("cells = [4, 1, 1]", "cells = [99999999999999999999999, 1, 1]"),
    "wrong-types.toml": 'mesh = 1\nmaterial = "soft"\ntendon = {a = 1}\n',
    "duplicate-tables.toml": BEAM + "\n[mesh]\ngenerator = \"trunk\"\n",
    "control-chars.toml": "description = \"\x00\x01\x1b\"\n" + BEAM,
    "long-line.toml": "description = \"" + "x" * 20000 + "\"\n" + BEAM,
    "many-keys.toml": "[solver]\n" + "".join(f"k{i} = {i}\n" for i in range(400)),
}
for name, text in sc.items():
    write("scenario", name, text)

# ---- gmsh
m22 = fixture("box_msh22.msh")
m41 = fixture("box_msh41.msh")
b41 = fixture("box_msh41_bin_le.msh")
b41be = fixture("box_msh41_bin_be_size4.msh")
write("gmsh", "valid-22.msh", m22)
write("gmsh", "valid-41.msh", m41)
write("gmsh", "valid-41-bin-le.msh", b41)
write("gmsh", "valid-41-bin-be4.msh", b41be)
for cut in (1, 13, len(m22) // 2, len(m22) - 5):
    write("gmsh", f"trunc-22-{cut}.msh", m22[:cut])
for cut in (30, len(b41) // 2, len(b41) - 20):
    write("gmsh", f"trunc-41-bin-{cut}.msh", b41[:cut])
write("gmsh", "empty.msh", b"")
write("gmsh", "only-header.msh", b"$MeshFormat\n")
write("gmsh", "huge-node-count.msh", m22.replace(b"$Nodes\n8\n", b"$Nodes\n18446744073709551615\n"))
write("gmsh", "huge-element-count.msh", m22.replace(b"$Elements\n10\n", b"$Elements\n99999999999\n"))
write("gmsh", "huge-ntags.msh", m22.replace(b"20 4 2 2 1", b"20 4 18446744073709551615 2 1"))
write("gmsh", "negative-node-tag.msh", m22.replace(b"7 -0.5 0 0.125", b"-7 -0.5 0 0.125"))
write("gmsh", "negative-element-node.msh", m22.replace(b"20 4 2 2 1 7 3 1 100", b"20 4 2 2 1 -7 3 1 100"))
write("gmsh", "nan-coordinate.msh", m22.replace(b"7 -0.5 0 0.125", b"7 nan 0 0.125"))
write("gmsh", "inf-coordinate.msh", m22.replace(b"7 -0.5 0 0.125", b"7 -inf 0 1e999"))
write("gmsh", "crlf.msh", m22.replace(b"\n", b"\r\n"))
write("gmsh", "no-newlines.msh", m22.replace(b"\n", b" "))
write("gmsh", "nul-bytes.msh", m22.replace(b"\n", b"\n\x00"))
write("gmsh", "v41-huge-blocks.msh", m41.replace(b"3 8 1 100", b"18446744073709551615 8 1 100"))
write("gmsh", "v41-huge-block-size.msh", m41.replace(b"0 1 0 3\n", b"0 1 0 18446744073709551615\n"))
write("gmsh", "v41-element-block-huge.msh", m41.replace(b"3 1 4 3\n", b"3 1 4 18446744073709551615\n"))
write("gmsh", "v41-total-mismatch.msh", m41.replace(b"5 10 1 51", b"5 11 1 51"))
write("gmsh", "v41-parametric-dim9.msh", m41.replace(b"1 2 1 2\n", b"9 2 1 2\n"))
write("gmsh", "unknown-version.msh", m22.replace(b"2.2 0 8", b"3.0 0 8"))
write("gmsh", "version-nan.msh", m22.replace(b"2.2 0 8", b"nan 0 8"))
write("gmsh", "binary-22.msh", m22.replace(b"2.2 0 8", b"2.2 1 8"))
write("gmsh", "binary-size-16.msh", b41.replace(b"4.1 1 8", b"4.1 1 16"))
write("gmsh", "unclosed-section.msh", b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Comments\nhello\n")
write("gmsh", "binary-unclosed-section.msh", b"$MeshFormat\n4.1 1 8\n\x01\x00\x00\x00\n$EndMeshFormat\n$Foo\n\xff\xfe")
write("gmsh", "elements-before-nodes.msh", b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Elements\n0\n$EndElements\n")
write("gmsh", "two-node-sections.msh", m22.replace(b"$Elements", m22[m22.index(b"$Nodes"):m22.index(b"$Elements")] + b"$Elements", 1))
write("gmsh", "tet-repeated-node.msh", m22.replace(b"20 4 2 2 1 7 3 1 100", b"20 4 2 2 1 7 7 7 7"))
write("gmsh", "all-same-point.msh",
      b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 0 0 0\n3 0 0 0\n4 0 0 0\n$EndNodes\n"
      b"$Elements\n1\n1 4 0 1 2 3 4\n$EndElements\n")
write("gmsh", "huge-coordinates.msh",
      b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 1e308 0 0\n3 0 1e308 0\n4 0 0 1e308\n$EndNodes\n"
      b"$Elements\n1\n1 4 0 1 2 3 4\n$EndElements\n")
write("gmsh", "tiny-coordinates.msh",
      b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 5e-324 0 0\n3 0 5e-324 0\n4 0 0 5e-324\n$EndNodes\n"
      b"$Elements\n1\n1 4 0 1 2 3 4\n$EndElements\n")
# Binary 4.1 with absurd block and element counts right after the header.
hdr = b"$MeshFormat\n4.1 1 8\n" + struct.pack("<i", 1) + b"\n$EndMeshFormat\n$Nodes\n"
write("gmsh", "bin-huge-blocks.msh", hdr + struct.pack("<QQQQ", 2**63, 2**63, 1, 2**64 - 1))
write("gmsh", "bin-block-huge-nodes.msh", hdr + struct.pack("<QQQQ", 1, 1, 1, 1) + struct.pack("<iiiQ", 3, 1, 0, 2**62))
write("gmsh", "bin-nan-node.msh", hdr + struct.pack("<QQQQ", 1, 1, 1, 1) + struct.pack("<iiiQ", 3, 1, 0, 1)
      + struct.pack("<Q", 1) + struct.pack("<ddd", float("nan"), 0.0, 0.0) + b"\n$EndNodes\n")
elhdr = (hdr + struct.pack("<QQQQ", 1, 1, 1, 1) + struct.pack("<iiiQ", 3, 1, 0, 1)
         + struct.pack("<Q", 1) + struct.pack("<ddd", 0.0, 0.0, 0.0) + b"\n$EndNodes\n$Elements\n")
write("gmsh", "bin-element-type-unknown.msh", elhdr + struct.pack("<QQQQ", 1, 1, 1, 1) + struct.pack("<iiiQ", 3, 1, 9999, 1))
write("gmsh", "bin-element-type-negative.msh", elhdr + struct.pack("<QQQQ", 1, 1, 1, 1) + struct.pack("<iiiQ", 3, 1, -4, 1))
write("gmsh", "bin-element-count-huge.msh", elhdr + struct.pack("<QQQQ", 1, 1, 1, 1) + struct.pack("<iiiQ", 3, 1, 4, 2**61))
# Physical groups: repeated MSH 2.2 elements, grouped triangles (one no face), $Entities and
# $PhysicalNames gone wrong.
write("gmsh", "groups-22-repeated.msh", m22.replace(b"$Elements\n10\n", b"$Elements\n13\n").replace(
    b"$EndElements", b"90 4 2 5 1 3 1 100 56\n91 2 2 6 1 7 3 12\n92 2 2 6 1 7 55 9\n$EndElements"))
write("gmsh", "groups-41-surface.msh", m41.replace(b"$Entities\n1 1 0 1\n", b"$Entities\n1 1 1 1\n").replace(
    b"0 2 1 -1\n", b"0 2 1 -1\n1 -0.5 0 0.125 1.25 2.5 0.125 2 -4 2147483647 0\n"))
write("gmsh", "groups-41-entities-huge.msh", m41.replace(b"$Entities\n1 1 0 1", b"$Entities\n1 1 0 18446744073709551615"))
write("gmsh", "groups-41-physical-huge.msh", m41.replace(b"1.25 2.5 3 1 1 0", b"1.25 2.5 3 18446744073709551615 1 0"))
write("gmsh", "groups-bin-entities-huge.msh", b41.replace(
    b"$Entities\n" + struct.pack("<QQQQ", 1, 0, 0, 1), b"$Entities\n" + struct.pack("<QQQQ", 1, 0, 0, 2**62)))
write("gmsh", "groups-names-unquoted.msh", m22.replace(b'2 1 "skin"', b'2 1 skin'))
write("gmsh", "groups-names-huge-tag.msh", m22.replace(b'2 1 "skin"', b'2 -9223372036854775808 "skin"'))

# ---- vtk
va = fixture("box_v2_ascii.vtk")
vb = fixture("box_v2_binary_double.vtk")
vf = fixture("box_v3_binary_float.vtk")
v5a = fixture("box_v51_ascii.vtk")
v5b = fixture("box_v51_binary.vtk")
for name, data in [("valid-v2-ascii.vtk", va), ("valid-v2-binary.vtk", vb), ("valid-v3-float.vtk", vf),
                   ("valid-v51-ascii.vtk", v5a), ("valid-v51-binary.vtk", v5b)]:
    write("vtk", name, data)
for cut in (10, len(va) // 2, len(va) - 3):
    write("vtk", f"trunc-ascii-{cut}.vtk", va[:cut])
for cut in (len(vb) // 3, len(vb) // 2, len(vb) - 7):
    write("vtk", f"trunc-binary-{cut}.vtk", vb[:cut])
for cut in (len(v5b) // 2, len(v5b) - 9):
    write("vtk", f"trunc-v51-binary-{cut}.vtk", v5b[:cut])
write("vtk", "empty.vtk", b"")
write("vtk", "header-only.vtk", b"# vtk DataFile Version 2.0\n")
H = b"# vtk DataFile Version 2.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\n"
write("vtk", "huge-points.vtk", H + b"POINTS 18446744073709551615 double\n0 0 0\n")
write("vtk", "points-times-3-overflow.vtk", H + b"POINTS 6148914691236517206 double\n0 0 0\n")
write("vtk", "huge-cells.vtk", H + b"POINTS 1 double\n0 0 0\nCELLS 99999999999 99999999999\n")
write("vtk", "cells-more-than-size.vtk", H + b"POINTS 1 double\n0 0 0\nCELLS 5 2\n1 0\n")
write("vtk", "cell-claims-huge.vtk", H + b"POINTS 4 double\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 1 5\n2147483647 0 1 2 3\nCELL_TYPES 1\n10\n")
write("vtk", "cell-claims-negative.vtk", H + b"POINTS 4 double\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 1 5\n-4 0 1 2 3\nCELL_TYPES 1\n10\n")
TET = H + b"POINTS 4 double\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n10\n"
write("vtk", "valid-one-tet.vtk", TET)
write("vtk", "negative-index.vtk", TET.replace(b"4 0 1 2 3", b"4 0 -1 2 3"))
write("vtk", "index-out-of-range.vtk", TET.replace(b"4 0 1 2 3", b"4 0 1 2 4"))
write("vtk", "index-i64-max.vtk", TET.replace(b"4 0 1 2 3", b"4 0 1 2 9223372036854775807"))
write("vtk", "nan-point.vtk", TET.replace(b"0 0 0 1 0 0", b"nan 0 0 1 0 0"))
write("vtk", "inf-point.vtk", TET.replace(b"0 0 0 1 0 0", b"inf 0 0 1e999 0 0"))
write("vtk", "flat-tet.vtk", TET.replace(b"0 0 1\n", b"1 1 0\n"))
write("vtk", "tet-with-3-points.vtk", TET.replace(b"CELLS 1 5\n4 0 1 2 3", b"CELLS 1 4\n3 0 1 2"))
write("vtk", "types-mismatch.vtk", TET.replace(b"CELL_TYPES 1\n10", b"CELL_TYPES 2\n10 10"))
write("vtk", "no-tets.vtk", TET.replace(b"CELL_TYPES 1\n10", b"CELL_TYPES 1\n5"))
write("vtk", "float-cell-types.vtk", TET.replace(b"CELL_TYPES 1\n10", b"CELL_TYPES 1\n10.5"))
write("vtk", "crlf.vtk", TET.replace(b"\n", b"\r\n"))
write("vtk", "version-9.vtk", TET.replace(b"Version 2.0", b"Version 9.0"))
write("vtk", "version-garbage.vtk", TET.replace(b"Version 2.0", b"Version 2.x.y"))
write("vtk", "polydata.vtk", TET.replace(b"UNSTRUCTURED_GRID", b"POLYDATA"))
write("vtk", "unknown-scalar.vtk", TET.replace(b"POINTS 4 double", b"POINTS 4 quad"))
write("vtk", "field-overflow.vtk", H + b"FIELD f 1\na 4294967296 4294967296 double\n")
write("vtk", "field-huge-arrays.vtk", H + b"FIELD f 18446744073709551615\n")
write("vtk", "field-metadata-loop.vtk", H + b"FIELD f 1\n" + b"METADATA\nINFORMATION 0\n\n" * 500)
write("vtk", "metadata-unterminated.vtk", H + b"METADATA\nINFORMATION 0\nNAME x\n")
write("vtk", "repeated-keyword.vtk", H + b"POINTS 0 double\n" * 400)
V5 = b"# vtk DataFile Version 5.1\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 double\n0 0 0 1 0 0 0 1 0 0 0 1\n"
write("vtk", "v51-offsets-decreasing.vtk", V5 + b"CELLS 3 4\nOFFSETS vtktypeint64\n0 4 2\nCONNECTIVITY vtktypeint64\n0 1 2 3\nCELL_TYPES 2\n10 10\n")
write("vtk", "v51-offsets-not-zero.vtk", V5 + b"CELLS 2 4\nOFFSETS vtktypeint64\n1 4\nCONNECTIVITY vtktypeint64\n0 1 2 3\nCELL_TYPES 1\n10\n")
write("vtk", "v51-offsets-negative.vtk", V5 + b"CELLS 2 4\nOFFSETS vtktypeint64\n0 -4\nCONNECTIVITY vtktypeint64\n0 1 2 3\nCELL_TYPES 1\n10\n")
write("vtk", "v51-offsets-huge.vtk", V5 + b"CELLS 2 4\nOFFSETS vtktypeint64\n0 9223372036854775807\nCONNECTIVITY vtktypeint64\n0 1 2 3\nCELL_TYPES 1\n10\n")
write("vtk", "v51-no-offsets.vtk", V5 + b"CELLS 0 0\nOFFSETS vtktypeint64\nCONNECTIVITY vtktypeint64\nCELL_TYPES 0\n")
write("vtk", "v51-float-offsets.vtk", V5 + b"CELLS 2 4\nOFFSETS double\n0 4\nCONNECTIVITY vtktypeint64\n0 1 2 3\nCELL_TYPES 1\n10\n")
B = b"# vtk DataFile Version 2.0\nt\nBINARY\nDATASET UNSTRUCTURED_GRID\n"
write("vtk", "binary-nan-point.vtk", B + b"POINTS 1 double\n" + struct.pack(">ddd", float("nan"), 0, 0))
write("vtk", "binary-u64-huge-index.vtk", B + b"POINTS 4 float\n" + struct.pack(">12f", *([0.0] * 12))
      + b"\nCELLS 1 5\n" + struct.pack(">5i", 4, 0, 1, 2, -2147483648) + b"\nCELL_TYPES 1\n" + struct.pack(">i", 10))
write("vtk", "binary-garbage-after-header.vtk", B + bytes(range(256)) * 4)
write("vtk", "binary-header-trailing-data.vtk", B + b"POINTS 1 double junk\n" + b"\0" * 24)
# Seeded pseudo-random bytes.
state = 12345
junk = bytearray()
for _ in range(2048):
    state = (state * 6364136223846793005 + 1442695040888963407) % 2**64
    junk.append(state >> 56)
write("vtk", "random.vtk", bytes(junk))
write("gmsh", "random.msh", bytes(junk))
write("gmsh", "header-then-random.msh", b"$MeshFormat\n4.1 1 8\n" + bytes(junk))
write("vtk", "header-then-random.vtk", B + bytes(junk))
