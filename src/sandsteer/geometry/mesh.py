"""Triangle meshes of wheels: the record the force kernel reads, and its entry check (SPEC §3).

A :class:`TriMesh` lives in the wheel body frame: origin at the wheel centre, y along the axle
(pointing to the rover's left for a left-hand wheel), x and z spanning the wheel's side plane.
Lengths in metres.
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import MeshError

#: Plausible extent of a mesh handed to the force model [m] (SPEC §3: "plausible size").
MIN_EXTENT_M = 1e-3
MAX_EXTENT_M = 2.0
#: A triangle whose area is below this fraction of (largest extent)^2 counts as degenerate.
DEGENERATE_AREA_FRACTION = 1e-12


@dataclass(frozen=True, eq=False)
class TriMesh:
    """A closed triangle mesh with outward normals.

    vertices (V, 3) positions in the wheel body frame [m]; faces (F, 3) vertex indices,
    counter-clockwise seen from outside. Arrays are copied and made read-only; construct
    through :meth:`from_arrays` to have the mesh checked (:func:`check_mesh`).
    """

    vertices: np.ndarray
    faces: np.ndarray
    name: str = "mesh"

    def __post_init__(self):
        vertices = np.array(self.vertices, dtype=np.float64)
        faces = np.array(self.faces, dtype=np.int64)
        if vertices.ndim != 2 or vertices.shape[1] != 3:
            raise MeshError(f"{self.name}: vertices must have shape (V, 3), got {vertices.shape}")
        if faces.ndim != 2 or faces.shape[1] != 3 or faces.shape[0] == 0:
            raise MeshError(f"{self.name}: faces must have shape (F, 3) with F > 0, got {faces.shape}")
        if faces.min() < 0 or faces.max() >= len(vertices):
            raise MeshError(f"{self.name}: a face refers to a vertex that does not exist")
        vertices.setflags(write=False)
        faces.setflags(write=False)
        object.__setattr__(self, "vertices", vertices)
        object.__setattr__(self, "faces", faces)

    @classmethod
    def from_arrays(cls, vertices, faces, name="mesh"):
        """A checked mesh: raises :class:`MeshError` naming the first problem found."""
        mesh = cls(vertices, faces, name)
        check_mesh(mesh)
        return mesh

    @cached_property
    def _corners(self):
        return self.vertices[self.faces]

    @cached_property
    def centroids(self):
        """(F, 3) triangle centroids [m]."""
        out = self._corners.mean(axis=1)
        out.setflags(write=False)
        return out

    @cached_property
    def _cross(self):
        c = self._corners
        return np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])

    @cached_property
    def areas(self):
        """(F,) triangle areas [m^2]."""
        out = 0.5 * np.linalg.norm(self._cross, axis=1)
        out.setflags(write=False)
        return out

    @cached_property
    def normals(self):
        """(F, 3) outward unit normals [-] (zero rows for degenerate triangles)."""
        norm = np.linalg.norm(self._cross, axis=1)
        out = np.divide(self._cross, norm[:, None], out=np.zeros_like(self._cross), where=norm[:, None] > 0)
        out.setflags(write=False)
        return out

    @property
    def triangle_count(self):
        return int(self.faces.shape[0])

    @cached_property
    def surface_area_m2(self):
        return float(self.areas.sum())

    @cached_property
    def volume_m3(self):
        """Enclosed volume [m^3] by the divergence theorem; positive when normals point out."""
        c = self._corners
        return float(np.einsum("ij,ij->i", c[:, 0], np.cross(c[:, 1], c[:, 2])).sum() / 6.0)

    @cached_property
    def extents_m(self):
        """(3,) size of the axis-aligned bounding box [m]."""
        return np.ptp(self.vertices, axis=0)

    @cached_property
    def outer_radius_m(self):
        """Largest distance of a vertex from the axle (the body y axis) [m]."""
        return float(np.hypot(self.vertices[:, 0], self.vertices[:, 2]).max())

    @cached_property
    def width_m(self):
        """Extent along the axle [m]."""
        return float(self.extents_m[1])

    def mirrored_y(self, name=None):
        """The mirror image through the plane y = 0 (a right-hand wheel from a left-hand one),
        triangulation included, with the winding reversed so normals stay outward."""
        vertices = self.vertices * np.array([1.0, -1.0, 1.0])
        return TriMesh(vertices, self.faces[:, ::-1], name or f"{self.name} (mirrored)")

    def to_trimesh(self):
        import trimesh  # imported when a mesh is read or written, not by every command

        return trimesh.Trimesh(self.vertices, self.faces, process=False)


def check_mesh(mesh):
    """Refuse a mesh the force model cannot use (SPEC §3), naming the first problem.

    Checks, in order: finite coordinates; plausible size (1 mm to 2 m); no degenerate
    triangle; closed (every edge shared by exactly two triangles); consistently oriented
    (each shared edge traversed once in each direction); normals outward (positive volume).
    """
    name = mesh.name
    if not np.all(np.isfinite(mesh.vertices)):
        raise MeshError(f"{name}: vertex coordinates are not all finite (NaN or infinity)")
    extent = float(mesh.extents_m.max())
    if not MIN_EXTENT_M <= extent <= MAX_EXTENT_M:
        raise MeshError(
            f"{name}: size {extent:.4g} m is outside the plausible {MIN_EXTENT_M:g}-{MAX_EXTENT_M:g} m"
            " (wrong mesh units?)"
        )
    small = mesh.areas <= DEGENERATE_AREA_FRACTION * extent**2
    if np.any(small):
        raise MeshError(f"{name}: {int(small.sum())} degenerate (zero-area) triangles, e.g. face {int(np.argmax(small))}")
    tm = mesh.to_trimesh()
    if not tm.is_watertight:
        raise MeshError(f"{name}: mesh is not closed (some edges do not join exactly two triangles)")
    if not tm.is_winding_consistent:
        raise MeshError(f"{name}: triangle orientation is inconsistent (normals not all outward)")
    if not mesh.volume_m3 > 0.0:
        raise MeshError(f"{name}: normals point inward (negative enclosed volume)")
