"""Wheel generators: spiral-lugged (the study's wheel), smooth cylinder, straight-grousered.

All three are solids of one construction: a closed side profile that is star-shaped about the
axle (its polar angle strictly increases around it), swept across the width with an optional
twist, and closed by two flat side faces. Side faces are meshed as a band of rays and rings
under the profile, with an inner disc whose rings coarsen toward the axle: triangles stay
small where the sand reaches (near the rim) and few where it rarely does (near the hub).

Body frame (SPEC §1): y along the axle; a point at polar angle psi and radius rho sits at
(rho cos psi, y, rho sin psi). Positive spin about +y carries a point from psi to a smaller
psi: at the bottom (psi = -pi/2) it moves toward -x while the wheel rolls toward +x.
"""

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError, MeshError
from ..limits import MAX_TRIANGLES
from ..validate import check_number, is_count
from .mesh import TriMesh

# --- the profile -------------------------------------------------------------------------


def _resample_polar(corner_psi, corner_rho, segment_m, piece_factor=None):
    """Sample the closed polyline through polar corners (psi strictly increasing over one turn)
    so that no chord of piece i exceeds ``segment_m * piece_factor[i]``, keeping every corner.
    Returns (psi, rho) arrays."""
    psi_out, rho_out = [], []
    n = len(corner_psi)
    for i, pieces in enumerate(_piece_counts(corner_psi, corner_rho, segment_m, piece_factor)):
        p0, r0 = corner_psi[i], corner_rho[i]
        p1 = corner_psi[(i + 1) % n] + (2.0 * math.pi if i == n - 1 else 0.0)
        r1 = corner_rho[(i + 1) % n]
        t = np.arange(pieces) / pieces
        psi_out.append(p0 + t * (p1 - p0))
        rho_out.append(r0 + t * (r1 - r0))
    return np.concatenate(psi_out), np.concatenate(rho_out)


def _piece_counts(corner_psi, corner_rho, segment_m, piece_factor=None):
    """How many chords :func:`_resample_polar` cuts each piece into."""
    counts = []
    n = len(corner_psi)
    for i in range(n):
        piece_m = segment_m * (1.0 if piece_factor is None else piece_factor[i])
        p0, r0 = corner_psi[i], corner_rho[i]
        p1 = corner_psi[(i + 1) % n] + (2.0 * math.pi if i == n - 1 else 0.0)
        r1 = corner_rho[(i + 1) % n]
        # along a piece the radius is linear in angle (an Archimedean spiral or a circle)
        length = math.hypot(r1 - r0, 0.5 * (r0 + r1) * (p1 - p0))
        counts.append(max(1, math.ceil(length / piece_m)))
    return counts


def _spiral_corners(tip_radius_m, root_radius_m, lugs, flank_fraction):
    """Corners of the spiral-lug profile (SPEC §3): per lug sector, a steep face from the root
    up to the tip over (1 - flank_fraction) of the sector, then the flank, an Archimedean
    spiral (radius linear in angle), back down to the root of the next lug.

    The steep face is on the side of smaller psi, so at the bottom of a wheel spinning
    forward it leads and faces the sand it pushes back (a ratchet tooth); the long flank
    trails."""
    sector = 2.0 * math.pi / lugs
    psi, rho = [], []
    for i in range(lugs):
        start = -math.pi + i * sector
        psi += [start, start + (1.0 - flank_fraction) * sector]
        rho += [root_radius_m, tip_radius_m]
    return np.array(psi), np.array(rho)


def _grouser_profile(rim_radius_m, height_m, thickness_m, count, segment_m):
    """Rim circle with ``count`` flat radial plates of constant thickness: each plate face is
    the line at distance thickness/2 from the plate's mid-plane, so its polar angle changes
    strictly with radius and the profile stays star-shaped."""
    tip = rim_radius_m + height_m
    half_t = 0.5 * thickness_m
    sector = 2.0 * math.pi / count
    psi, rho = [], []
    # the plate faces get twice the resolution: at shallow sinkage they carry most of the force
    n_face = max(2, math.ceil(2.0 * height_m / segment_m))
    face_r = rim_radius_m + height_m * np.arange(n_face + 1) / n_face
    for i in range(count):
        centre = -math.pi + (i + 0.5) * sector
        lead = centre - np.arcsin(half_t / face_r)
        trail = centre + np.arcsin(half_t / face_r[::-1])
        top_span = trail[0] - lead[-1]
        n_top = max(1, math.ceil(tip * top_span / segment_m))
        top = lead[-1] + top_span * np.arange(1, n_top) / n_top
        next_lead = centre + sector - math.asin(half_t / rim_radius_m)
        gap = next_lead - trail[-1]
        n_gap = max(1, math.ceil(rim_radius_m * gap / segment_m))
        rim = trail[-1] + gap * np.arange(1, n_gap) / n_gap
        psi += [lead, top, trail, rim]
        rho += [face_r, np.full(len(top), tip), face_r[::-1], np.full(len(rim), rim_radius_m)]
    return np.concatenate(psi), np.concatenate(rho)


# --- the solid ---------------------------------------------------------------------------


def _zipper(a_keys, b_keys, a_ids, b_ids):
    """Triangles joining two polylines A and B ordered by a common key (radius or angle),
    starting from the edge A[0]-B[0] and ending at A[-1]-B[-1]."""
    tris = []
    i = j = 0
    while i < len(a_ids) - 1 or j < len(b_ids) - 1:
        if j == len(b_ids) - 1 or (i < len(a_ids) - 1 and a_keys[i + 1] <= b_keys[j + 1]):
            tris.append((a_ids[i], b_ids[j], a_ids[i + 1]))
            i += 1
        else:
            tris.append((a_ids[i], b_ids[j], b_ids[j + 1]))
            j += 1
    return tris


class _Points:
    """Vertex store for one side face, in polar coordinates (psi, rho)."""

    def __init__(self, first_id):
        self.psi, self.rho = [], []
        self.first_id = first_id

    def add(self, psi, rho):
        self.psi.append(psi)
        self.rho.append(rho)
        return self.first_id + len(self.psi) - 1


def _face_rings(profile_rho, segment_m, side_factor):
    """The rings of a flat side face under a star-shaped profile (see :func:`_side_face`):
    the radius r_band of the band's feet, the band's rings (ascending radii) and the inner
    disc's rings as (radius, point count), outermost first."""
    r_band = 0.97 * float(profile_rho.min())
    r_max = float(profile_rho.max())

    def spacing(radius):
        # one segment at the rim, four at the axle: fine where the sand reaches first, coarse
        # toward the hub, and proportional to the segment everywhere (so that halving the
        # segment quadruples the side-face triangles)
        return side_factor * segment_m * (1.0 + 3.0 * (r_max - radius) / r_max)

    rings, radius = [], r_max
    while radius - spacing(radius) > r_band + 0.5 * spacing(radius):
        radius -= spacing(radius)
        rings.append(radius)
    # inner disc: rings whose spacing grows toward the axle, each with about as many points
    # as keep its triangles near-equilateral
    disc, radius = [], r_band
    while True:
        step = spacing(radius)
        radius -= step
        count = max(6, round(2.0 * math.pi * radius / step))
        if radius < 1.5 * step or count <= 6:
            break
        disc.append((radius, count))
    return r_band, np.array(rings[::-1]), disc


def _side_face(profile_psi, profile_rho, boundary_ids, first_id, segment_m, side_factor):
    """Triangulate the flat side face under a star-shaped profile, with rings
    ``side_factor`` times the segment apart at the rim.

    Returns (psi, rho) of the new interior vertices (ids from ``first_id``) and the triangles
    as id triples (orientation not yet fixed)."""
    points = _Points(first_id)
    n = len(profile_psi)
    r_band, rings, disc = _face_rings(profile_rho, segment_m, side_factor)
    feet = [points.add(p, r_band) for p in profile_psi]
    rays = []
    for k in range(n):
        inner = rings[rings < profile_rho[k] - 0.3 * segment_m]
        ids = [feet[k]] + [points.add(profile_psi[k], r) for r in inner] + [boundary_ids[k]]
        rays.append((np.concatenate(([r_band], inner, [profile_rho[k]])), ids))
    tris = []
    for k in range(n):
        (ka, ia), (kb, ib) = rays[k], rays[(k + 1) % n]
        tris += _zipper(ka, kb, ia, ib)
    outer_psi = np.asarray(profile_psi, dtype=float)
    outer_ids = feet
    for radius, count in disc:
        ring_psi = outer_psi[0] + 2.0 * math.pi * np.arange(count) / count
        ring_ids = [points.add(p, radius) for p in ring_psi]
        tris += _zip_rings(outer_psi, outer_ids, ring_psi, ring_ids)
        outer_psi, outer_ids = ring_psi, ring_ids
    centre = points.add(0.0, 0.0)
    m = len(outer_ids)
    tris += [(outer_ids[i], outer_ids[(i + 1) % m], centre) for i in range(m)]
    return np.array(points.psi), np.array(points.rho), tris


#: Triangle counts up to this are exact; above it :meth:`triangle_count` may return a lower
#: bound (still above it), so that counting never costs what building would.
EXACT_COUNT_LIMIT = 20_000_000


def swept_triangle_count(profile_rho, slices, segment_m, side_factor):
    """The number of triangles :func:`swept_profile_mesh` makes of this profile over
    ``slices`` intervals, counted without making them (the same rings, the same zips); above
    :data:`EXACT_COUNT_LIMIT`, possibly a lower bound above that limit."""
    profile_rho = np.asarray(profile_rho, dtype=float)
    k = len(profile_rho)
    tread = 2 * k * slices
    # rings lie at most 4 side_factor segments apart across the face, and each holds at least
    # 12 triangles of each face: past 4e6 steps there are more than 2.4e7 triangles
    steps = float(profile_rho.max()) / (side_factor * segment_m)
    if tread > EXACT_COUNT_LIMIT or steps > 4e6:
        return max(tread, int(min(6.0 * steps, 1e18)))
    _, rings, disc = _face_rings(profile_rho, segment_m, side_factor)
    # a zip of polylines of a and b points makes a + b - 2 triangles; a ray holds its foot, the
    # band rings below its profile point, and the profile point
    inner = np.searchsorted(rings, profile_rho - 0.3 * segment_m, side="left")
    band = 2 * int(np.sum(inner + 1))
    counts = [k] + [count for _, count in disc]
    rings_zip = sum(a + b for a, b in zip(counts[:-1], counts[1:]))
    return tread + 2 * (band + rings_zip + counts[-1])


def _zip_rings(a_psi, a_ids, b_psi, b_ids):
    """Join two closed concentric rings (angles ascending, B[0] at or after A[0])."""
    a_key = np.append(a_psi, a_psi[0] + 2.0 * math.pi)
    b_key = np.append(b_psi, b_psi[0] + 2.0 * math.pi)
    return _zipper(a_key, b_key, list(a_ids) + [a_ids[0]], list(b_ids) + [b_ids[0]])


def _squared_distance(p, q):
    """|p - q|^2 over the last axis, summed x, y, z in that order (as a sum over one point)."""
    diff = p - q
    return diff[..., 0] ** 2 + diff[..., 1] ** 2 + diff[..., 2] ** 2


def swept_profile_mesh(profile_psi, profile_rho, y_m, twist_rad, segment_m, name, side_factor=1.0):
    """Closed mesh of a star-shaped side profile swept across slices y_m with twist.

    profile_psi, profile_rho (K,) the profile [rad, m], psi strictly increasing over one turn;
    y_m (S+1,) ascending slice positions [m]; twist_rad (S+1,) rotation of the profile at each
    slice about the axle [rad]; segment_m the target edge length [m]; side_factor the ring
    spacing of the flat side faces at the rim in segments (depth is linear over a flat face,
    so the centroid rule needs fewer triangles there than on the tread).
    Tread quads split along their shorter diagonal, ties mirrored about y = 0, so a profile
    swept with a twist that is even in y gives a mesh mirror-symmetric about y = 0,
    triangulation included.
    """
    profile_psi = np.asarray(profile_psi, dtype=float)
    profile_rho = np.asarray(profile_rho, dtype=float)
    y_m = np.asarray(y_m, dtype=float)
    twist_rad = np.asarray(twist_rad, dtype=float)
    k_count, s_count = len(profile_psi), len(y_m)
    angle = profile_psi[None, :] + twist_rad[:, None]
    tread = np.stack(
        [profile_rho * np.cos(angle), np.broadcast_to(y_m[:, None], angle.shape), profile_rho * np.sin(angle)],
        axis=-1,
    ).reshape(-1, 3)
    vid = np.arange(s_count * k_count).reshape(s_count, k_count)
    # quad (s, k) has corners a = (s, k), b = (s, k + 1), c = (s + 1, k + 1), d = (s + 1, k)
    a, b = vid[:-1], np.roll(vid[:-1], -1, axis=1)
    c, d = np.roll(vid[1:], -1, axis=1), vid[1:]
    # split along the shorter diagonal (a twisted tread makes sheared quads); ties go to a-c
    # for y > 0 and b-d for y < 0, so mirror images split alike
    ac = _squared_distance(tread[a], tread[c])
    bd = _squared_distance(tread[b], tread[d])
    upper = (0.5 * (y_m[:-1] + y_m[1:]) >= 0.0)[:, None]
    split_ac = (ac < bd * (1.0 - 1e-9)) | (upper & (ac <= bd * (1.0 + 1e-9)))
    split_ac = split_ac[..., None]
    first = np.where(split_ac, np.stack([a, c, b], axis=-1), np.stack([a, d, b], axis=-1))
    second = np.where(split_ac, np.stack([a, d, c], axis=-1), np.stack([b, d, c], axis=-1))
    faces = [np.stack([first, second], axis=-2).reshape(-1, 3)]  # quad by quad, as (s, k) ascend
    vertices = [tread]
    next_id = len(tread)
    face_psi, face_rho, face_tris = _side_face(profile_psi, profile_rho, list(range(k_count)), k_count, segment_m,
                                               side_factor)
    face_tris = np.array(face_tris, dtype=np.int64).reshape(-1, 3)
    for s, outward in ((0, -1.0), (s_count - 1, 1.0)):
        # the template numbers boundary vertices 0..K-1 and its interior vertices from K on
        ident = np.concatenate([vid[s], np.arange(len(face_psi)) + next_id])
        psi = face_psi + twist_rad[s]
        pts = np.stack([face_rho * np.cos(psi), np.full(len(psi), y_m[s]), face_rho * np.sin(psi)], axis=1)
        vertices.append(pts)
        next_id += len(pts)
        ids = ident[face_tris]
        p = np.concatenate(vertices)[ids]
        normal_y = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 1]
        faces.append(np.where((normal_y * outward > 0)[:, None], ids, ids[:, [0, 2, 1]]))
    return TriMesh(np.concatenate(vertices), np.concatenate(faces), name)


def _slices(width_m, count):
    """Slice positions across the width: ``count`` equal intervals, symmetric about y = 0."""
    return width_m * (np.arange(count + 1) / count - 0.5)


def check_triangles(wheel, allow_large=False):
    """Refuse to build ``wheel`` when its mesh would exceed :data:`MAX_TRIANGLES` (counted from
    its parameters, before anything is built), unless ``allow_large``."""
    if allow_large:
        return
    count = wheel.triangle_count()
    if count > MAX_TRIANGLES:
        many = f"{count:,}" if count <= EXACT_COUNT_LIMIT else f"at least {count:,}"
        steep = f", steep_factor={wheel.steep_factor:g}" if hasattr(wheel, "steep_factor") else ""
        raise MeshError(f"{wheel.kind} wheel (segment_mm={wheel.segment_mm:g}, slices={wheel.slices}, "
                        f"side_factor={wheel.side_factor:g}{steep}): {many} triangles, more than the "
                        f"{MAX_TRIANGLES:,} sandsteer builds (a larger segment_mm or fewer slices; "
                        "--allow-large-mesh to build it anyway)")


@dataclass(frozen=True)
class SpiralWheel:
    """The study's spiral-lugged wheel (SPEC §3); defaults are the 0.12 m x 0.06 m wheel.

    Each of ``lugs`` lugs is a steep face and an Archimedean flank between ``root_radius_m``
    and ``tip_radius_m``. Across the width the profile twists by ``twist_deg``: mirrored
    (chevron) means that twist over each half-width, from 0 at the mid-plane to twist_deg at
    both side faces, so the mid-plane leads; single-sided means twist_deg from one side face
    to the other. ``segment_mm`` is the target edge length around the profile and on the side
    faces; ``slices`` the number of intervals across the width. Both set the resolution;
    halving the one and doubling the other gives four times the triangles. ``side_factor``:
    ring spacing of the flat side faces at the rim, in segments. ``steep_factor``: edge length
    around the profile of the steep faces, in segments (they are nearly straight in side view,
    so the clipped rule needs few points on them; 0.5 meshes them twice as finely as the
    flanks). Every resolution parameter but ``segment_mm`` and ``slices`` is a ratio of
    ``segment_mm``, so scaling those two scales the whole mesh (:func:`refined_by_triangles`).
    The default resolution (2.5 mm, 28 slices, side rings 8 segments apart, steep chords of
    0.7 segments: 12,648 triangles) is the leanest found that meets SPEC §3 with the clipped
    rule (README "Wheels"; tests/physics/test_resolution.py); until issue 12 part 3 it was
    1.25 mm, 20 slices, 3 and 0.5 (23,240 triangles).
    """

    tip_radius_m: float = 0.06
    root_radius_m: float = 0.039
    width_m: float = 0.06
    lugs: int = 6
    twist_deg: float = 30.0
    mirrored: bool = True
    flank_fraction: float = 0.9
    segment_mm: float = 2.5
    slices: int = 28
    side_factor: float = 8.0
    steep_factor: float = 0.7

    kind = "spiral"

    @property
    def outer_radius_m(self):
        return self.tip_radius_m

    def __post_init__(self):
        for name in ("tip_radius_m", "root_radius_m", "width_m", "segment_mm", "side_factor", "steep_factor"):
            check_number(f"wheel parameter {name}", getattr(self, name), "positive")
        if not self.root_radius_m < self.tip_radius_m:
            raise InputError("wheel parameter root_radius_m must be smaller than tip_radius_m")
        if not (is_count(self.lugs) and self.lugs >= 1):
            raise InputError(f"wheel parameter lugs must be a positive integer, got {self.lugs!r}")
        if not 0.0 < self.flank_fraction < 1.0:
            raise InputError(f"wheel parameter flank_fraction must lie in (0, 1), got {self.flank_fraction!r}")
        if not abs(self.twist_deg) < 180.0:
            raise InputError(f"wheel parameter twist_deg must lie in (-180, 180), got {self.twist_deg!r}")
        if not (is_count(self.slices) and self.slices >= 2 and self.slices % 2 == 0):
            raise InputError(f"wheel parameter slices must be an even integer >= 2, got {self.slices!r}")

    def refined(self, factor=2):
        """The same wheel with ``factor`` times finer resolution in both directions."""
        return replace(self, segment_mm=self.segment_mm / factor, slices=self.slices * factor)

    def triangle_count(self):
        """Triangles of :meth:`mesh`, counted from the parameters (above EXACT_COUNT_LIMIT
        possibly a lower bound)."""
        if 4 * self.lugs * self.slices > EXACT_COUNT_LIMIT:  # at least two profile points per lug
            return 4 * self.lugs * self.slices
        corners = _spiral_corners(self.tip_radius_m, self.root_radius_m, self.lugs, self.flank_fraction)
        k = sum(_piece_counts(*corners, self.segment_mm * 1e-3, [self.steep_factor, 1.0] * self.lugs))
        if 2 * k * self.slices > EXACT_COUNT_LIMIT:
            return 2 * k * self.slices
        return swept_triangle_count(self._profile()[1], self.slices, self.segment_mm * 1e-3, self.side_factor)

    def _profile(self):
        corners = _spiral_corners(self.tip_radius_m, self.root_radius_m, self.lugs, self.flank_fraction)
        # the steep faces are the even pieces, the flanks the odd ones
        return _resample_polar(*corners, self.segment_mm * 1e-3, [self.steep_factor, 1.0] * self.lugs)

    def mesh(self, allow_large=False):
        """The closed mesh [m] in the wheel body frame; over MAX_TRIANGLES it is refused
        before it is built unless ``allow_large``."""
        check_triangles(self, allow_large)
        segment_m = self.segment_mm * 1e-3
        psi, rho = self._profile()
        y = _slices(self.width_m, self.slices)
        twist = math.radians(self.twist_deg)
        if self.mirrored:
            twist_at = twist * np.abs(y) / (0.5 * self.width_m)
        else:
            twist_at = twist * (y / self.width_m + 0.5)
        return swept_profile_mesh(psi, rho, y, twist_at, segment_m, "spiral wheel", self.side_factor)


@dataclass(frozen=True)
class SmoothWheel:
    """A closed cylinder with flat side faces (SPEC §3: radius 0.06 m, width 0.06 m);
    resolution as for :class:`SpiralWheel`."""

    radius_m: float = 0.06
    width_m: float = 0.06
    segment_mm: float = 2.0
    slices: int = 4
    side_factor: float = 3.0

    kind = "smooth"

    @property
    def outer_radius_m(self):
        return self.radius_m

    def __post_init__(self):
        for name in ("radius_m", "width_m", "segment_mm", "side_factor"):
            check_number(f"wheel parameter {name}", getattr(self, name), "positive")
        if not (is_count(self.slices) and self.slices >= 2 and self.slices % 2 == 0):
            raise InputError(f"wheel parameter slices must be an even integer >= 2, got {self.slices!r}")

    def refined(self, factor=2):
        return replace(self, segment_mm=self.segment_mm / factor, slices=self.slices * factor)

    def _count(self):
        # an even count keeps the cylinder symmetric fore and aft (and its bounding-box centre
        # on the axle, where a re-imported file puts it by default)
        return max(12, 2 * math.ceil(math.pi * self.radius_m / (self.segment_mm * 1e-3)))

    def triangle_count(self):
        """Triangles of :meth:`mesh`, counted from the parameters (above EXACT_COUNT_LIMIT
        possibly a lower bound)."""
        if 2 * self._count() * self.slices > EXACT_COUNT_LIMIT:
            return 2 * self._count() * self.slices
        return swept_triangle_count(np.full(self._count(), self.radius_m), self.slices, self.segment_mm * 1e-3,
                                    self.side_factor)

    def mesh(self, allow_large=False):
        """The closed mesh [m] in the wheel body frame; over MAX_TRIANGLES it is refused
        before it is built unless ``allow_large``."""
        check_triangles(self, allow_large)
        segment_m = self.segment_mm * 1e-3
        count = self._count()
        psi = -math.pi + 2.0 * math.pi * np.arange(count) / count
        y = _slices(self.width_m, self.slices)
        return swept_profile_mesh(psi, np.full(count, self.radius_m), y, np.zeros_like(y), segment_m, "smooth wheel",
                                  self.side_factor)


@dataclass(frozen=True)
class GrouserWheel:
    """The smooth cylinder with ``grousers`` straight radial plates across the full width
    (SPEC §3), each ``grouser_height_mm`` tall and ``grouser_thickness_mm`` thick. Its side
    faces keep the tread's resolution (side_factor 1): coarser rings cut through the plates'
    narrow ends and cost 2-4 % of the skidding force at shallow sinkage."""

    radius_m: float = 0.06
    width_m: float = 0.06
    grousers: int = 12
    grouser_height_mm: float = 5.0
    grouser_thickness_mm: float = 2.0
    segment_mm: float = 1.5
    slices: int = 4
    side_factor: float = 1.0

    kind = "grouser"

    @property
    def outer_radius_m(self):
        return self.radius_m + 1e-3 * self.grouser_height_mm

    def __post_init__(self):
        for name in ("radius_m", "width_m", "grouser_height_mm", "grouser_thickness_mm", "segment_mm", "side_factor"):
            check_number(f"wheel parameter {name}", getattr(self, name), "positive")
        if not (is_count(self.grousers) and self.grousers >= 1):
            raise InputError(f"wheel parameter grousers must be a positive integer, got {self.grousers!r}")
        gap = 2.0 * math.pi * self.radius_m / self.grousers
        if not self.grouser_thickness_mm * 1e-3 < min(0.5 * gap, 2.0 * self.radius_m):
            raise InputError("wheel parameter grouser_thickness_mm must be below half the grouser spacing and below the wheel diameter")
        if not (is_count(self.slices) and self.slices >= 2 and self.slices % 2 == 0):
            raise InputError(f"wheel parameter slices must be an even integer >= 2, got {self.slices!r}")

    def refined(self, factor=2):
        return replace(self, segment_mm=self.segment_mm / factor, slices=self.slices * factor)

    def triangle_count(self):
        """Triangles of :meth:`mesh`, counted from the parameters (above EXACT_COUNT_LIMIT
        possibly a lower bound)."""
        segment_m = self.segment_mm * 1e-3
        # each plate has two faces of n_face + 1 points, and the gaps cover over half the rim
        n_face = max(2, math.ceil(2.0 * self.grouser_height_mm * 1e-3 / segment_m))
        k = self.grousers * 2 * (n_face + 1) + max(0, math.floor(math.pi * self.radius_m / segment_m) - self.grousers)
        if 2 * k * self.slices > EXACT_COUNT_LIMIT:
            return 2 * k * self.slices
        return swept_triangle_count(self._profile()[1], self.slices, segment_m, self.side_factor)

    def _profile(self):
        return _grouser_profile(self.radius_m, self.grouser_height_mm * 1e-3, self.grouser_thickness_mm * 1e-3,
                                self.grousers, self.segment_mm * 1e-3)

    def mesh(self, allow_large=False):
        """The closed mesh [m] in the wheel body frame; over MAX_TRIANGLES it is refused
        before it is built unless ``allow_large``."""
        check_triangles(self, allow_large)
        segment_m = self.segment_mm * 1e-3
        psi, rho = self._profile()
        y = _slices(self.width_m, self.slices)
        return swept_profile_mesh(psi, rho, y, np.zeros_like(y), segment_m, "grouser wheel", self.side_factor)


#: Generators by the name users give them (``--wheel smooth|spiral|grouser``).
WHEEL_TYPES = {"spiral": SpiralWheel, "smooth": SmoothWheel, "grouser": GrouserWheel}

#: Generator parameters added after rover TOMLs were first recorded (sweep manifests, run
#: summaries), with the value every wheel had before: a record without the key ran that value.
KEYS_ADDED = {"spiral": {"steep_factor": 0.5}}


def refined_by_triangles(generator, factor):
    """The same built-in wheel with at least ``factor`` times the triangles, and about that many
    (SPEC §3 convergence checks, ``sandsteer wheel --refine K``): the slice count multiplied by
    sqrt(factor), rounded to an even count, and the segment length divided by sqrt(factor) and
    then shortened until the count is reached; every other resolution parameter is a ratio of
    those two (the side rings' spacing, the steep faces' segments) and follows. Divided by
    sqrt(factor) alone the segment gave 7.5-7.7x for K = 8: a coarse wheel's counts are rounded
    up (whole chords per profile piece, a side face's rings at their floor, a fan at the rim), so
    the finer counts fall short of the ratio."""
    check_number("--refine", factor, "positive")
    scale = math.sqrt(factor)
    slices = max(2, 2 * int(round(generator.slices * scale / 2.0)))
    target = factor * generator.triangle_count()
    coarse = replace(generator, segment_mm=generator.segment_mm / scale, slices=slices)
    if coarse.triangle_count() >= target:
        return coarse
    # bisect on the segment between sqrt(factor) and twice as fine: the count falls as it grows
    long_mm, short_mm = coarse.segment_mm, 0.5 * coarse.segment_mm
    if replace(coarse, segment_mm=short_mm).triangle_count() < target:
        return replace(coarse, segment_mm=short_mm)
    for _ in range(40):
        mid_mm = 0.5 * (long_mm + short_mm)
        if replace(coarse, segment_mm=mid_mm).triangle_count() >= target:
            short_mm = mid_mm
        else:
            long_mm = mid_mm
    return replace(coarse, segment_mm=short_mm)
