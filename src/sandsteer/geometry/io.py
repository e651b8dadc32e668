"""Mesh files: import STL/OBJ/PLY through trimesh with declared units, axle and centre;
export STL (SPEC §3: any mesh from a file, with a unit scale and axis mapping at import)."""

import logging
import os
import tempfile
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from ..errors import InputError, MeshError
from ..limits import check_file_size
from ..units import mm_to_m
from .mesh import TriMesh, check_mesh

#: Length of one file unit in metres.
UNITS_M = {"m": 1.0, "mm": 1e-3}

#: Proper rotations taking file coordinates to the wheel body frame, with the file's axle
#: axis onto body y (cyclic permutations, so normals keep pointing outward).
AXLE_TO_BODY = {
    "y": np.eye(3),
    "z": np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]),  # (x, y, z) -> (y, z, x)
    "x": np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),  # (x, y, z) -> (z, x, y)
}

MESH_SUFFIXES = (".stl", ".obj", ".ply")

# trimesh reports recoverable oddities through logging; the CLI's one line says what matters
logging.getLogger("trimesh").setLevel(logging.ERROR)


def load_mesh(path, mesh_units="m", axle="y", centre_mm=None):
    """Read a closed mesh and place it in the wheel body frame.

    mesh_units 'm' or 'mm' (the file's length unit); axle 'x', 'y' or 'z' (the file's axle
    axis, mapped onto body y); centre_mm (3,) the axle centre in file coordinates [mm], by
    default the centre of the mesh's bounding box. A mesh whose triangles are consistently
    wound but inside out is turned outward; any other defect is refused (:class:`MeshError`).
    """
    path = Path(path)
    if mesh_units not in UNITS_M:
        raise InputError(f"unknown mesh units {mesh_units!r} (choose m or mm)")
    if axle not in AXLE_TO_BODY:
        raise InputError(f"unknown axle axis {axle!r} (choose x, y or z)")
    if path.is_dir():
        raise InputError(f"mesh file {path}: is a folder, not a mesh file")
    if not path.is_file():
        raise InputError(f"mesh file {path}: no such file")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise InputError(f"mesh file {path}: unsupported type (use {', '.join(MESH_SUFFIXES)})")
    check_file_size(path, "mesh", "mesh file")
    kind = path.suffix[1:].upper()
    import trimesh  # imported when a mesh is read or written, not by every command

    try:
        # unprocessed: trimesh's processing silently drops triangles with NaN or infinite corners
        loaded = trimesh.load(path, force="mesh", process=False)
    except ImportError as exc:  # a reader trimesh needs is not installed: not the file's fault
        raise InputError(f"mesh file {path}: cannot be read, trimesh lacks a module ({exc}); "
                         "reinstall sandsteer") from None
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise InputError(f"mesh file {path}: not a valid {kind} file ({type(exc).__name__}: {exc})") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise InputError(f"mesh file {path}: no triangles could be read (not a valid {kind} file, or an empty one)")
    if not np.all(np.isfinite(loaded.vertices)):
        raise MeshError(f"mesh file {path}: vertex coordinates are not all finite (NaN or infinity)")
    loaded.process()  # merge duplicate vertices (STL stores each triangle's corners apart)
    vertices = np.asarray(loaded.vertices, dtype=float)
    faces = np.asarray(loaded.faces, dtype=np.int64)
    scale = UNITS_M[mesh_units]
    if centre_mm is None:
        centre = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    else:
        centre = mm_to_m(np.asarray(centre_mm, dtype=float)) / scale
    body = (vertices - centre) * scale @ AXLE_TO_BODY[axle].T
    mesh = TriMesh(body, faces, name=f"mesh file {path}")
    if mesh.volume_m3 < 0.0 and loaded.is_winding_consistent:
        mesh = TriMesh(body, faces[:, ::-1], name=mesh.name)
    check_mesh(mesh)
    return mesh


def export_stl(mesh, path):
    """Write ``mesh`` as binary STL in metres, atomically (a partial file never appears)."""
    path = Path(path)
    if path.suffix.lower() != ".stl":
        raise InputError(f"export file {path}: must end in .stl")
    if not path.parent.exists():
        raise InputError(f"export file {path}: folder {path.parent} does not exist")
    import trimesh

    data = trimesh.exchange.stl.export_stl(mesh.to_trimesh())
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise InputError(f"export file {path}: cannot be written ({exc.strerror})") from None
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        # mkstemp creates the file private (0600); give it the mode an ordinary write would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):  # e.g. the path is a folder: bad input, not a crash
            raise InputError(f"export file {path}: cannot be written ({exc.strerror})") from None
        raise


@dataclass(frozen=True)
class FileWheel:
    """A wheel whose mesh comes from a file (``--wheel PATH``, or ``type = "file"`` in a rover
    TOML): the path and how to read it, as for :func:`load_mesh`. Loaded once, on first use."""

    path: str
    mesh_units: str = "m"
    axle: str = "y"
    centre_mm: tuple | None = None

    kind = "file"

    def __post_init__(self):
        object.__setattr__(self, "path", str(self.path))
        if self.centre_mm is not None:
            object.__setattr__(self, "centre_mm", tuple(float(c) for c in self.centre_mm))
        if self.mesh_units not in UNITS_M:
            raise InputError(f"unknown mesh units {self.mesh_units!r} (choose m or mm)")
        if self.axle not in AXLE_TO_BODY:
            raise InputError(f"unknown axle axis {self.axle!r} (choose x, y or z)")

    @cached_property
    def _mesh(self):
        return load_mesh(self.path, self.mesh_units, self.axle, self.centre_mm)

    def mesh(self):
        return self._mesh

    @property
    def outer_radius_m(self):
        return self._mesh.outer_radius_m
