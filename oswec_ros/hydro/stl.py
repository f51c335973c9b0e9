"""STL files of imported geometry (``flap.stl`` / ``base.stl``) [m].

A small built-in reader (ASCII or binary; no meshio needed), an ASCII writer
for the export of the meshes, and the file digest for the hydro cache key.
"""

from __future__ import annotations

import hashlib
import struct
from pathlib import Path

import numpy as np

from .geometry_checks import StlError


def read_stl(path: str | Path, *, field_name: str = "stl") -> np.ndarray:
    """Triangles of an ASCII or binary STL file, shape (n, 3, 3) [m].

    Raises :class:`StlError` (naming ``field_name`` and the file) when the file
    is missing, empty, truncated or has no usable triangle.
    """
    path = Path(path)
    if not path.is_file():
        raise StlError(f"{field_name}: STL file {path} does not exist")
    data = path.read_bytes()
    if len(data) == 0:
        raise StlError(f"{field_name}: STL file {path} is empty")
    tris = None
    if len(data) >= 84:
        (n,) = struct.unpack("<I", data[80:84])
        if n > 0 and len(data) == 84 + 50 * n:
            rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                                count=n, offset=84)
            tris = rec["v"].astype(float)
    if tris is None:
        try:
            text = data.decode("ascii")
        except UnicodeDecodeError:
            raise StlError(f"{field_name}: {path} is neither a valid binary STL (size does not match "
                           f"its triangle count) nor ASCII text") from None
        if not text.lstrip().lower().startswith("solid"):
            raise StlError(f"{field_name}: {path} is not an STL file (no 'solid' header)")
        verts = []
        for lineno, line in enumerate(text.splitlines(), 1):
            parts = line.split()
            if parts and parts[0].lower() == "vertex":
                try:
                    verts.append([float(p) for p in parts[1:4]])
                except ValueError:
                    raise StlError(f"{field_name}: {path} line {lineno}: bad vertex {line.strip()!r}") from None
                if len(parts) != 4:
                    raise StlError(f"{field_name}: {path} line {lineno}: bad vertex {line.strip()!r}")
        if len(verts) == 0 or len(verts) % 3:
            raise StlError(f"{field_name}: {path} has {len(verts)} vertices, not a whole number of "
                           f"triangles (truncated file?)")
        tris = np.asarray(verts, float).reshape(-1, 3, 3)
    if not np.all(np.isfinite(tris)):
        raise StlError(f"{field_name}: {path} has non-finite coordinates")
    area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
    tris = tris[area > 1e-12]
    if len(tris) < 4:
        raise StlError(f"{field_name}: {path} has {len(tris)} non-degenerate triangles: not a closed surface")
    return tris


def write_stl(path: str | Path, triangles: np.ndarray, *, name: str = "oswec") -> Path:
    """Write triangles (n, 3, 3) as an ASCII STL with outward normals from the vertex order."""
    path = Path(path)
    tris = np.asarray(triangles, float)
    if tris.ndim != 3 or tris.shape[1:] != (3, 3) or len(tris) == 0:
        raise ValueError(f"write_stl: expected triangles of shape (n, 3, 3), got {tris.shape}")
    nrm = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    lines = [f"solid {name}"]
    for n_, t in zip(nrm, tris):
        lines.append(f"  facet normal {n_[0]:.9e} {n_[1]:.9e} {n_[2]:.9e}")
        lines.append("    outer loop")
        lines.extend(f"      vertex {v[0]:.9e} {v[1]:.9e} {v[2]:.9e}" for v in t)
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append(f"endsolid {name}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def file_digest(path: str | Path) -> str:
    """sha256 of a file's bytes (for the cache key of imported geometry)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
