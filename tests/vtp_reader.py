"""An independent reader of VTK XML PolyData (``.vtp``) and ParaView collections (``.pvd``) for tests.

It knows only the file format (inline ``binary`` arrays: base64 of a UInt64 byte count and the
data, in one stream; or, in files of older versions, raw appended blocks each led by its byte
count), not :mod:`liggghts_drum.paraview`'s code.
"""

from __future__ import annotations

import base64
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

_TYPES = {"Float64": "<f8", "Float32": "<f4", "Int64": "<i8", "Int32": "<i4", "UInt8": "u1"}


def read_vtp(path) -> dict:
    """An independent VTK XML PolyData reader: points, arrays by name, cells, field data."""
    raw = Path(path).read_bytes()
    blob = b""
    if b"<AppendedData" in raw:
        start = raw.index(b'<AppendedData encoding="raw">')
        blob = raw[raw.index(b"_", start) + 1 :]
        root = ET.fromstring(raw[:start].decode() + "</VTKFile>")
    else:
        root = ET.fromstring(raw.decode("ascii"))
    assert root.get("type") == "PolyData" and root.get("header_type") == "UInt64"
    assert root.get("byte_order") == "LittleEndian"
    piece = root.find("PolyData/Piece")

    def array(el):
        if el.get("format") == "binary":
            data = base64.b64decode("".join((el.text or "").split()))
            off = 0
        else:
            data, off = blob, int(el.get("offset"))
        nbytes = int(np.frombuffer(data[off : off + 8], "<u8")[0])
        a = np.frombuffer(data[off + 8 : off + 8 + nbytes], _TYPES[el.get("type")])
        assert a.nbytes == nbytes, "byte count and data disagree"
        k = int(el.get("NumberOfComponents", "1"))
        return a.reshape(-1, k) if k > 1 else a

    out = {
        "n_points": int(piece.get("NumberOfPoints")),
        "n_verts": int(piece.get("NumberOfVerts")),
        "n_polys": int(piece.get("NumberOfPolys")),
        "points": array(piece.find("Points/DataArray")),
        "point_data": {el.get("Name"): array(el) for el in piece.findall("PointData/DataArray")},
        "cell_data": {el.get("Name"): array(el) for el in piece.findall("CellData/DataArray")},
        "field": {el.get("Name"): float(el.text) for el in root.findall("PolyData/FieldData/DataArray")},
    }
    for tag in ("Verts", "Polys"):
        arrays = {el.get("Name"): array(el) for el in piece.findall(f"{tag}/DataArray")}
        out[tag.lower()] = np.split(arrays["connectivity"], arrays["offsets"][:-1]) if len(arrays["offsets"]) else []
    return out


def read_pvd(path) -> list[tuple[float, Path]]:
    root = ET.parse(path).getroot()
    assert root.get("type") == "Collection"
    return [(float(d.get("timestep")), Path(path).parent / d.get("file")) for d in root.iter("DataSet")]
