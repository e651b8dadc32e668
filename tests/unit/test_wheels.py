"""Wheel generators and the mesh entry check (SPEC §3).

Property tests draw random valid wheels at coarse resolution and check what every generated
mesh must satisfy (closed, outward, exact outer radius and width, side faces that tile the
profile, mirror symmetry where the wheel is symmetric). The exact-geometry tests compare the
default wheels with closed-form areas and volumes; the lug tests check the spiral profile and
the chevron twist vertex by vertex against the law in the SpiralWheel docstring. The vectorised
builder is checked bit for bit against the loop builder it replaced.
"""

import dataclasses
import hashlib
import math

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from sandsteer.errors import InputError, MeshError
from sandsteer.geometry.mesh import TriMesh, check_mesh
from sandsteer.geometry import wheels
from sandsteer.geometry.wheels import GrouserWheel, SmoothWheel, SpiralWheel, refined_by_triangles
from tests.reference.wheel_mesh import swept_profile_mesh_loops

PROPERTY = settings(max_examples=25, deadline=None)
MIRROR = np.array([1.0, -1.0, 1.0])

# --- helpers -----------------------------------------------------------------------------


def polar(points):
    """(N, 3) body-frame points -> polar angle psi [rad] and radius rho [m] about the axle."""
    return np.arctan2(points[:, 2], points[:, 0]), np.hypot(points[:, 0], points[:, 2])


def angle_gap(a, b):
    """Smallest absolute difference of two angles [rad], elementwise with broadcasting."""
    return np.abs((np.asarray(a) - np.asarray(b) + math.pi) % (2.0 * math.pi) - math.pi)


def shoelace(psi, rho):
    """Area [m^2] of the polygon through polar points, taken in order of increasing angle."""
    order = np.argsort(psi)
    x, z = rho[order] * np.cos(psi[order]), rho[order] * np.sin(psi[order])
    return 0.5 * abs(float(np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z)))


def tread_mask(mesh):
    """Triangles that span two slices (the tread), as opposed to the flat side faces."""
    return np.ptp(mesh.vertices[mesh.faces][:, :, 1], axis=1) > 0.0


def end_face_mask(mesh, y_end):
    """Triangles with all three corners on the side face at y = y_end."""
    return np.all(mesh.vertices[mesh.faces][:, :, 1] == y_end, axis=1)


def end_profile(mesh, y_end):
    """Polar coordinates of the profile at one side face: the tread's vertices there."""
    ids = np.unique(mesh.faces[tread_mask(mesh)])
    ids = ids[mesh.vertices[ids, 1] == y_end]
    return polar(mesh.vertices[ids])


def slice_positions(mesh):
    return np.unique(mesh.vertices[np.unique(mesh.faces[tread_mask(mesh)]), 1])


def spiral_twist(wheel, y):
    """Rotation of the profile at slice position y [m] (SpiralWheel docstring) [rad]."""
    twist = math.radians(wheel.twist_deg)
    if wheel.mirrored:
        return twist * np.abs(y) / (0.5 * wheel.width_m)
    return twist * (np.asarray(y) / wheel.width_m + 0.5)


def spiral_radius(wheel, psi):
    """Profile radius [m] at angle psi of the untwisted profile (SPEC §3, SpiralWheel
    docstring): per sector, from -pi on, a linear rise root -> tip over (1 - flank_fraction)
    of the sector (the steep face), then an Archimedean flank tip -> root over the rest."""
    sector = 2.0 * math.pi / wheel.lugs
    u = ((np.asarray(psi) + math.pi) % (2.0 * math.pi)) % sector / sector
    steep = 1.0 - wheel.flank_fraction
    a, b = wheel.root_radius_m, wheel.tip_radius_m
    return np.where(u < steep, a + (b - a) * u / steep, b - (b - a) * (u - steep) / wheel.flank_fraction)


def spiral_profile_area(wheel):
    """Area [m^2] of the exact (curved) spiral profile: 0.5 * integral of r(psi)^2 dpsi with r
    linear in psi on every piece, so each lug sector gives sector * (a^2 + a b + b^2) / 6."""
    a, b = wheel.root_radius_m, wheel.tip_radius_m
    return math.pi * (a * a + a * b + b * b) / 3.0


def grouser_profile_area(wheel):
    """Area [m^2] of the exact grouser profile: the rim disc plus, per plate, the part of the
    annulus rim..tip within thickness/2 of the plate's mid-plane."""
    half_t = 0.5 * wheel.grouser_thickness_mm * 1e-3
    rim = wheel.radius_m
    tip = rim + wheel.grouser_height_mm * 1e-3

    def half_strip(r):  # area of {|p| <= r, |p . n| <= half_t, p . m > 0}
        return half_t * math.sqrt(r * r - half_t * half_t) + r * r * math.asin(half_t / r)

    return math.pi * rim**2 + wheel.grousers * (half_strip(tip) - half_strip(rim))


def assert_same_triangles(mesh_a, mesh_b, tol=1e-12):
    """The two meshes hold the same set of triangles (corner sets), one to one."""
    assert mesh_a.triangle_count == mesh_b.triangle_count
    dist, match = cKDTree(mesh_b.centroids).query(mesh_a.centroids)
    assert dist.max() < tol
    assert len(np.unique(match)) == mesh_a.triangle_count
    a = mesh_a.vertices[mesh_a.faces]
    b = mesh_b.vertices[mesh_b.faces][match]
    corner_dist = np.linalg.norm(a[:, :, None, :] - b[:, None, :, :], axis=-1).min(axis=2)
    assert corner_dist.max() < tol


def assert_valid_wheel_mesh(mesh, outer_radius_m, width_m):
    """What every generated wheel mesh must satisfy, whatever its type."""
    check_mesh(mesh)
    assert np.all(mesh.areas > 0.0)
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, rtol=0, atol=1e-12)
    independent = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False).volume
    assert mesh.volume_m3 > 0.0
    assert mesh.volume_m3 == pytest.approx(independent, rel=1e-9)
    assert mesh.outer_radius_m == pytest.approx(outer_radius_m, rel=0, abs=1e-9)
    assert mesh.width_m == pytest.approx(width_m, rel=0, abs=1e-12)
    half = 0.5 * width_m
    assert mesh.vertices[:, 1].min() == pytest.approx(-half, abs=1e-12)
    assert mesh.vertices[:, 1].max() == pytest.approx(half, abs=1e-12)
    # every triangle is either on the tread or on one of the two flat side faces
    ends = [end_face_mask(mesh, -half), end_face_mask(mesh, half)]
    assert np.all(tread_mask(mesh) ^ ends[0] ^ ends[1])
    for end, sign in zip(ends, (-1.0, 1.0)):
        # flat side faces face straight out along the axle ...
        np.testing.assert_allclose(mesh.normals[end], np.tile([0.0, sign, 0.0], (int(end.sum()), 1)), atol=1e-12)
        # ... and tile the profile polygon exactly once (no gap, no overlap)
        profile_area = shoelace(*end_profile(mesh, sign * half))
        assert mesh.areas[end].sum() == pytest.approx(profile_area, rel=1e-9)
    return profile_area


# --- strategies --------------------------------------------------------------------------

even_slices = st.sampled_from([2, 4, 6, 8, 10, 12, 14, 16])
# segment as a fraction of the radius: 40 to 160 segments around the profile
segment_fraction = st.floats(0.04, 0.15)


@st.composite
def spiral_wheels(draw):
    tip = draw(st.floats(0.02, 0.2))
    return SpiralWheel(
        tip_radius_m=tip,
        root_radius_m=tip * draw(st.floats(0.3, 0.9)),
        width_m=draw(st.floats(0.01, 0.2)),
        lugs=draw(st.integers(1, 12)),
        twist_deg=draw(st.floats(-60.0, 60.0)),
        mirrored=draw(st.booleans()),
        flank_fraction=draw(st.floats(0.5, 0.95)),
        segment_mm=1e3 * tip * draw(segment_fraction),
        slices=draw(even_slices),
    )


@st.composite
def smooth_wheels(draw):
    radius = draw(st.floats(0.02, 0.2))
    return SmoothWheel(
        radius_m=radius,
        width_m=draw(st.floats(0.01, 0.2)),
        segment_mm=1e3 * radius * draw(segment_fraction),
        slices=draw(even_slices),
    )


@st.composite
def grouser_wheels(draw):
    radius = draw(st.floats(0.02, 0.2))
    grousers = draw(st.integers(1, 24))
    # the validator admits thickness < half the rim arc per grouser; a single grouser thicker
    # than the wheel's diameter passes it, but mesh() then takes arcsin of a ratio above 1 and
    # fails, so thickness is capped at 2 r here
    max_thickness_mm = min(0.5 * 2.0 * math.pi * radius / grousers, 2.0 * radius) * 1e3
    return GrouserWheel(
        radius_m=radius,
        width_m=draw(st.floats(0.01, 0.2)),
        grousers=grousers,
        grouser_height_mm=1e3 * radius * draw(st.floats(0.02, 0.5)),
        grouser_thickness_mm=max_thickness_mm * draw(st.floats(0.02, 0.95)),
        segment_mm=1e3 * radius * draw(segment_fraction),
        slices=draw(even_slices),
    )


# --- properties of every generated mesh ---------------------------------------------------


@PROPERTY
@given(spiral_wheels())
def test_spiral_mesh_is_valid_with_exact_size(wheel):
    mesh = wheel.mesh()
    profile_area = assert_valid_wheel_mesh(mesh, wheel.tip_radius_m, wheel.width_m)
    # the twist only rotates the profile: both side faces have the same area
    ends = [end_face_mask(mesh, s * 0.5 * wheel.width_m) for s in (-1.0, 1.0)]
    assert mesh.areas[ends[0]].sum() == pytest.approx(mesh.areas[ends[1]].sum(), rel=1e-9)
    if wheel.twist_deg == 0.0:
        # untwisted: a prism
        assert mesh.volume_m3 == pytest.approx(wheel.width_m * profile_area, rel=1e-9)


@PROPERTY
@given(smooth_wheels())
def test_smooth_mesh_is_valid_with_exact_size(wheel):
    mesh = wheel.mesh()
    profile_area = assert_valid_wheel_mesh(mesh, wheel.radius_m, wheel.width_m)
    assert mesh.volume_m3 == pytest.approx(wheel.width_m * profile_area, rel=1e-9)
    psi, rho = end_profile(mesh, 0.5 * wheel.width_m)
    np.testing.assert_allclose(rho, wheel.radius_m, rtol=1e-12)
    # a regular polygon with no edge longer than the segment
    n = len(psi)
    assert 2.0 * wheel.radius_m * math.sin(math.pi / n) <= wheel.segment_mm * 1e-3 * (1.0 + 1e-12)
    assert profile_area == pytest.approx(0.5 * n * wheel.radius_m**2 * math.sin(2.0 * math.pi / n), rel=1e-12)


@PROPERTY
@given(grouser_wheels())
def test_grouser_mesh_is_valid_with_exact_size(wheel):
    mesh = wheel.mesh()
    tip = wheel.radius_m + 1e-3 * wheel.grouser_height_mm
    profile_area = assert_valid_wheel_mesh(mesh, tip, wheel.width_m)
    assert mesh.volume_m3 == pytest.approx(wheel.width_m * profile_area, rel=1e-9)
    psi, rho = end_profile(mesh, 0.5 * wheel.width_m)
    assert rho.min() == pytest.approx(wheel.radius_m, rel=1e-12)
    # the plates' flat faces: every profile point above the rim lies within thickness/2 of a
    # plate's mid-plane, and the points on a plate face exactly at thickness/2
    sector = 2.0 * math.pi / wheel.grousers
    centres = -math.pi + (np.arange(wheel.grousers) + 0.5) * sector
    raised = rho > wheel.radius_m * (1.0 + 1e-12)
    offset = np.abs(rho[raised, None] * np.sin(psi[raised, None] - centres[None, :]))
    nearest = offset.min(axis=1)
    half_t = 0.5e-3 * wheel.grouser_thickness_mm
    assert np.all(nearest <= half_t * (1.0 + 1e-9))
    on_face = rho[raised] < tip * (1.0 - 1e-12)
    np.testing.assert_allclose(nearest[on_face], half_t, rtol=1e-9)


@PROPERTY
@given(spiral_wheels())
def test_spiral_profile_follows_the_lug_law_at_every_slice(wheel):
    """Every tread vertex lies on the docstring's profile, rotated by the twist at its slice."""
    mesh = wheel.mesh()
    ids = np.unique(mesh.faces[tread_mask(mesh)])
    points = mesh.vertices[ids]
    psi, rho = polar(points)
    expected = spiral_radius(wheel, psi - spiral_twist(wheel, points[:, 1]))
    np.testing.assert_allclose(rho, expected, rtol=0, atol=1e-11)
    # the lug tips, exactly one per lug at every slice, sit where the twist law puts them
    sector = 2.0 * math.pi / wheel.lugs
    tip_psi = -math.pi + (np.arange(wheel.lugs) + 1.0 - wheel.flank_fraction) * sector
    slices = slice_positions(mesh)
    assert len(slices) == wheel.slices + 1
    for y in slices:
        at_tip = (points[:, 1] == y) & (np.abs(rho - wheel.tip_radius_m) <= 1e-12 * wheel.tip_radius_m)
        assert at_tip.sum() == wheel.lugs
        gaps = angle_gap(psi[at_tip][:, None], tip_psi[None, :] + spiral_twist(wheel, y))
        assert gaps.min(axis=1).max() < 1e-9
        assert gaps.min(axis=0).max() < 1e-9


@PROPERTY
@given(st.one_of(spiral_wheels(), smooth_wheels(), grouser_wheels()))
def test_mirror_image_is_valid_and_symmetric_wheels_are_their_own_mirror(wheel):
    mesh = wheel.mesh()
    image = mesh.mirrored_y()
    check_mesh(image)
    np.testing.assert_allclose(image.normals, mesh.normals * MIRROR, rtol=0, atol=1e-12)
    assert image.volume_m3 == pytest.approx(mesh.volume_m3, rel=1e-12)
    assert image.surface_area_m2 == pytest.approx(mesh.surface_area_m2, rel=1e-12)
    symmetric = wheel.kind != "spiral" or wheel.mirrored or wheel.twist_deg == 0.0
    if symmetric:
        assert_same_triangles(mesh, image)


# --- the vectorised builder, bit for bit -------------------------------------------------

#: sha256 of the vertices (little-endian float64) and faces (little-endian int64) of each mesh,
#: computed with the per-quad, per-triangle builder of main at c68a4f1 (the code kept in
#: tests/reference/wheel_mesh.py), before swept_profile_mesh was vectorised, on the project's
#: machine (x86-64, NumPy 2.4.6). The resolutions are written out, so that a change of the
#: generators' defaults leaves these meshes alone. A libm whose cos/sin round otherwise would
#: move the vertex hashes; test_swept_mesh_equals_the_loops_it_replaced holds on any machine.
MESH_SHA256 = {
    "spiral 1.25 mm x 20": (
        SpiralWheel(segment_mm=1.25, slices=20, side_factor=3.0, steep_factor=0.5), 23240,
        "0ef0824f94cc285499d27a99df89109b77fd363f22f6d0c8ac983e93f9793dfe",
        "ca1d63fdd4e3f3f979c3eea7935efc1d13a3d667c7c7e07a7ead341ea7a51f66"),
    "spiral 2.5 mm x 28": (
        SpiralWheel(segment_mm=2.5, slices=28, side_factor=8.0, steep_factor=0.7), 12648,
        "8b92e1c9c4042e501a491cc1fb2b60a017036fa6480fdec8053727ad191dbc5c",
        "095d7ca1105deaec01e7abc82663034fa57e58bcde613a21101da23244f91332"),
    "spiral 3 mm x 8": (
        SpiralWheel(segment_mm=3.0, slices=8, side_factor=3.0, steep_factor=0.5), 4644,
        "c9827e8aed989fbfa7cfe3365d2c24e1d946d4cf541d1fca16262395f1dbaa5a",
        "f5265d1f7c60de217c8c3d7a0c69d8bd60c434178a1fc60a441ee7cb647a0e2a"),
    "spiral one-sided twist": (
        SpiralWheel(segment_mm=3.0, slices=8, side_factor=3.0, steep_factor=0.5, mirrored=False, twist_deg=-20.0),
        4644,
        "b2c26170e36c2392278197776d14aefa68b4d901de19f163d2bd9803777ededd",
        "292c9c51c268ab87b0b539f635826135b27d78335bf8fc6bce569566a1c3c752"),
    "smooth": (
        SmoothWheel(segment_mm=2.0, slices=4, side_factor=3.0), 3060,
        "45894b2a6f8552cba6dc7e1ec090d378347f4c7a37e43f4ed4f1a484bf84b56f",
        "187b179c069a1cfc52e891bbe18b23c6abf81b05ae18cab30d0addccd8ad954f"),
    "grouser": (
        GrouserWheel(segment_mm=1.5, slices=4, side_factor=1.0), 12432,
        "350b7d8e0f2eff670db1da15105f3e739db4e2017f6cf72be19212865230618b",
        "98f10dfafa805497b50d6c809e26f71ee52c6cacc0e41b3ef4a92249d9fab61a"),
}


@pytest.mark.parametrize("name", MESH_SHA256)
def test_swept_mesh_has_the_bits_of_the_loop_builder(name):
    wheel, triangles, vertices_sha256, faces_sha256 = MESH_SHA256[name]
    mesh = wheel.mesh()
    assert mesh.triangle_count == triangles
    assert hashlib.sha256(np.ascontiguousarray(mesh.vertices, "<f8").tobytes()).hexdigest() == vertices_sha256
    assert hashlib.sha256(np.ascontiguousarray(mesh.faces, "<i8").tobytes()).hexdigest() == faces_sha256


@PROPERTY
@given(st.one_of(spiral_wheels(), smooth_wheels(), grouser_wheels()))
def test_swept_mesh_equals_the_loops_it_replaced(wheel):
    """The vectorised builder against the loop builder it replaced, on this machine: the same
    vertices and faces, in the same order, bit for bit."""
    mesh = wheel.mesh()
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(wheels, "swept_profile_mesh", swept_profile_mesh_loops)
        reference = wheel.mesh()
    assert reference.name == mesh.name
    assert mesh.vertices.tobytes() == reference.vertices.tobytes()
    assert np.array_equal(mesh.faces, reference.faces)


# --- exact geometry of the default wheels ------------------------------------------------


def test_smooth_wheel_converges_to_the_cylinder():
    r, w = 0.06, 0.06
    exact_volume = math.pi * r * r * w
    exact_area = 2.0 * math.pi * r * w + 2.0 * math.pi * r * r
    errors = []
    for wheel in (SmoothWheel(), SmoothWheel().refined()):
        mesh = wheel.mesh()
        errors.append(
            (abs(mesh.volume_m3 / exact_volume - 1.0), abs(mesh.surface_area_m2 / exact_area - 1.0))
        )
        # inscribed polygon: below the cylinder
        assert mesh.volume_m3 < exact_volume
        assert mesh.surface_area_m2 < exact_area
    assert errors[0][0] < 1e-3 and errors[0][1] < 1e-3
    # second-order convergence: halving the segment quarters the error
    assert 3.0 < errors[0][0] / errors[1][0] < 5.0
    assert 3.0 < errors[0][1] / errors[1][1] < 5.0


def test_smooth_wheel_area_and_volume_are_exactly_the_polygon_prism():
    wheel = SmoothWheel()
    mesh = wheel.mesh()
    n = len(end_profile(mesh, 0.5 * wheel.width_m)[0])
    # an even number of sides, at most one segment long (fore-aft symmetric)
    assert n == 2 * math.ceil(math.pi * wheel.radius_m / (wheel.segment_mm * 1e-3))
    r, w = wheel.radius_m, wheel.width_m
    polygon = 0.5 * n * r * r * math.sin(2.0 * math.pi / n)
    perimeter = 2.0 * n * r * math.sin(math.pi / n)
    assert mesh.volume_m3 == pytest.approx(w * polygon, rel=1e-12)
    assert mesh.surface_area_m2 == pytest.approx(w * perimeter + 2.0 * polygon, rel=1e-12)


def test_grouser_wheel_converges_to_the_rim_with_plates():
    wheel = GrouserWheel()
    mesh = wheel.mesh()
    exact = grouser_profile_area(wheel)
    assert mesh.volume_m3 == pytest.approx(wheel.width_m * exact, rel=1e-3)
    assert mesh.volume_m3 < wheel.width_m * exact
    assert mesh.outer_radius_m == pytest.approx(0.065, abs=1e-12)


def test_spiral_side_face_is_the_profile_polygon_and_converges_to_the_spiral():
    wheel = SpiralWheel()
    mesh = wheel.mesh()
    half = 0.5 * wheel.width_m
    exact = spiral_profile_area(wheel)
    for y in (-half, half):
        face_area = mesh.areas[end_face_mask(mesh, y)].sum()
        assert face_area == pytest.approx(shoelace(*end_profile(mesh, y)), rel=1e-12)
        # chords of a spiral that curves toward the axle cut inside it
        assert face_area < exact
        assert face_area == pytest.approx(exact, rel=1e-3)
    # 2.5 deg of twist per slice interval: the swept volume stays within 0.1 % of the prism
    assert mesh.volume_m3 == pytest.approx(wheel.width_m * exact, rel=1e-3)
    coarse, fine = (abs(m.areas[end_face_mask(m, half)].sum() / exact - 1.0) for m in (mesh, wheel.refined().mesh()))
    assert 3.0 < coarse / fine < 5.0


def test_default_spiral_wheel_matches_spec_defaults():
    wheel = SpiralWheel()
    assert (wheel.tip_radius_m, wheel.width_m, wheel.lugs, wheel.twist_deg, wheel.mirrored) == (0.06, 0.06, 6, 30.0, True)
    assert wheel.root_radius_m == pytest.approx(0.65 * wheel.tip_radius_m, rel=1e-12)
    mesh = wheel.mesh()
    assert_valid_wheel_mesh(mesh, 0.06, 0.06)


# --- the lug shape and the chevron -----------------------------------------------------------


@pytest.mark.parametrize("mirrored", [True, False])
def test_steep_face_rises_root_to_tip_within_its_share_of_the_sector(mirrored):
    wheel = SpiralWheel(mirrored=mirrored)
    mesh = wheel.mesh()
    ids = np.unique(mesh.faces[tread_mask(mesh)])
    y0 = -0.5 * wheel.width_m  # the untwisted end for a single-sided wheel
    if mirrored:
        y0 = 0.0  # the untwisted mid-plane of the chevron
    at_slice = ids[mesh.vertices[ids, 1] == y0]
    psi, rho = polar(mesh.vertices[at_slice])
    sector = 2.0 * math.pi / wheel.lugs
    steep = (1.0 - wheel.flank_fraction) * sector
    for i in range(wheel.lugs):
        start = -math.pi + i * sector
        rel = (psi - start) % (2.0 * math.pi)
        in_sector = rel < sector - 1e-9
        order = np.argsort(rel[in_sector])
        u, r = rel[in_sector][order], rho[in_sector][order]
        assert u[0] == pytest.approx(0.0, abs=1e-12) and r[0] == pytest.approx(wheel.root_radius_m, rel=1e-12)
        top = int(np.argmax(r))
        assert r[top] == pytest.approx(wheel.tip_radius_m, rel=1e-12)
        assert u[top] == pytest.approx(steep, abs=1e-12)
        rising, falling = np.diff(r[: top + 1]), np.diff(r[top:])
        assert np.all(rising > 0.0) and np.all(falling < 0.0)
        # the steep face climbs (tip - root) over its angle: far steeper than the flank
        face_slope = (wheel.tip_radius_m - wheel.root_radius_m) / steep
        flank_slope = (wheel.tip_radius_m - wheel.root_radius_m) / (sector - steep)
        np.testing.assert_allclose(rising / np.diff(u[: top + 1]), face_slope, rtol=1e-6)
        np.testing.assert_allclose(-falling / np.diff(u[top:]), flank_slope, rtol=1e-6)


def tip_angles(mesh, wheel, y):
    """Polar angles [rad] of the lug tips on the slice at y, sorted."""
    v = mesh.vertices
    psi, rho = polar(v)
    at = (v[:, 1] == y) & (np.abs(rho - wheel.tip_radius_m) <= 1e-12 * wheel.tip_radius_m)
    return np.sort(psi[at])


def test_chevron_profile_is_rotated_by_twist_at_both_side_faces():
    wheel = SpiralWheel()
    mesh = wheel.mesh()
    half = 0.5 * wheel.width_m
    mid = tip_angles(mesh, wheel, 0.0)
    assert len(mid) == wheel.lugs
    twist = math.radians(wheel.twist_deg)
    for y in (-half, half):
        side = tip_angles(mesh, wheel, y)
        gaps = angle_gap(side[:, None], mid[None, :] + twist)
        assert gaps.min(axis=1).max() < 1e-9
        # not the opposite rotation (30 deg is half a 60 deg sector, so check the slice next
        # to the mid-plane, rotated by one step of twist, to fix the sign)
    step = slice_positions(mesh)[wheel.slices // 2 + 1]
    near = tip_angles(mesh, wheel, step)
    gaps = angle_gap(near[:, None], mid[None, :] + twist * step / half)
    assert gaps.min(axis=1).max() < 1e-9
    gaps_wrong = angle_gap(near[:, None], mid[None, :] - twist * step / half)
    assert gaps_wrong.min(axis=1).min() > 1e-3


def test_chevron_is_its_own_mirror_image_triangulation_included():
    mesh = SpiralWheel().mesh()
    image = mesh.mirrored_y()
    assert_same_triangles(mesh, image)
    check_mesh(image)
    np.testing.assert_allclose(image.normals, mesh.normals * MIRROR, rtol=0, atol=1e-12)
    # same triangle order, mirrored corners
    np.testing.assert_array_equal(image.vertices, mesh.vertices * MIRROR)


def test_mirrored_single_sided_wheel_twists_the_other_way():
    wheel = SpiralWheel(mirrored=False, twist_deg=20.0)
    mesh = wheel.mesh()
    image = mesh.mirrored_y()
    check_mesh(image)
    half = 0.5 * wheel.width_m
    twist = math.radians(wheel.twist_deg)
    sector = 2.0 * math.pi / wheel.lugs
    for m, sign in ((mesh, 1.0), (image, -1.0)):
        # the tip at +w/2 is turned by +-twist from the tip at -w/2 (20 deg in a 60 deg sector,
        # so +20 and -20 are distinct modulo the sector)
        upper, lower = tip_angles(m, wheel, half), tip_angles(m, wheel, -half)
        gaps = angle_gap(upper[:, None], lower[None, :] + sign * twist)
        assert gaps.min(axis=1).max() < 1e-9
        wrong = angle_gap(upper[:, None], lower[None, :] - sign * twist)
        assert wrong.min() > 0.1 * sector
    # vertex for vertex, the image is the wheel of opposite twist turned by +twist about the axle
    other = SpiralWheel(mirrored=False, twist_deg=-20.0).mesh()
    psi, rho = polar(other.vertices)
    turned = np.stack([rho * np.cos(psi + twist), other.vertices[:, 1], rho * np.sin(psi + twist)], axis=1)
    dist, match = cKDTree(turned).query(image.vertices)
    assert dist.max() < 1e-12
    assert len(np.unique(match)) == len(image.vertices)


# --- resolution ----------------------------------------------------------------------------


@pytest.mark.parametrize("wheel", [SpiralWheel(), SmoothWheel(), GrouserWheel()], ids=lambda w: w.kind)
def test_refined_gives_about_four_times_the_triangles(wheel):
    fine = wheel.refined()
    assert fine.segment_mm == pytest.approx(0.5 * wheel.segment_mm)
    assert fine.slices == 2 * wheel.slices
    ratio = fine.mesh().triangle_count / wheel.mesh().triangle_count
    assert 3.0 < ratio < 5.0


def test_steep_factor_sets_the_steep_faces_edge_length_alone():
    """``steep_factor``: the steep faces' edge length around the profile in segments. It moves
    the points of the steep faces only (the flanks keep theirs), each face's chords at most
    steep_factor segments long, and the mesh stays closed and outward."""
    from sandsteer.geometry.wheels import _spiral_corners

    base = SpiralWheel(segment_mm=2.5, slices=8)
    corners = _spiral_corners(base.tip_radius_m, base.root_radius_m, base.lugs, base.flank_fraction)
    steep_m = math.hypot(base.tip_radius_m - base.root_radius_m,
                         0.5 * (base.tip_radius_m + base.root_radius_m) * (corners[0][1] - corners[0][0]))
    counts = {}
    for factor in (0.5, 1.6, 10.0):
        wheel = dataclasses.replace(base, steep_factor=factor)
        psi, _ = wheel._profile()
        # profile points per lug: the steep face's chords, then the flank's
        on_steep = np.sum((psi >= corners[0][0] - 1e-12) & (psi < corners[0][1] - 1e-12))
        assert on_steep == max(1, math.ceil(steep_m / (factor * 2.5e-3)))
        counts[factor] = len(psi)
        assert_valid_wheel_mesh(wheel.mesh(), 0.06, 0.06)
    assert counts[0.5] - counts[1.6] == 6 * (math.ceil(steep_m / 1.25e-3) - math.ceil(steep_m / 4e-3))


# --- the triangle cap ----------------------------------------------------------------------


@PROPERTY
@given(st.one_of(spiral_wheels(), smooth_wheels(), grouser_wheels()))
def test_triangle_count_from_the_parameters_is_the_mesh_count(wheel):
    assert wheel.triangle_count() == wheel.mesh().triangle_count


@pytest.mark.parametrize("wheel", [SpiralWheel(), SmoothWheel(), GrouserWheel()], ids=lambda w: w.kind)
def test_triangle_count_of_the_defaults_and_their_refinements(wheel):
    assert wheel.triangle_count() == wheel.mesh().triangle_count
    assert wheel.refined().triangle_count() == wheel.refined().mesh().triangle_count


@pytest.mark.parametrize("wheel", [
    SmoothWheel(segment_mm=0.01, slices=2000),   # grew to 3.7 GB in 90 s before it was killed
    SpiralWheel(segment_mm=1e-7),                # a profile of a billion points
    SpiralWheel(lugs=10**9),
    SpiralWheel(side_factor=1e-9),               # side faces of rings a nanometre apart
    GrouserWheel(segment_mm=1e-7),
    GrouserWheel(grousers=10**6, grouser_thickness_mm=1e-5),
], ids=["smooth 0.01 mm x 2000", "spiral 1e-7 mm", "1e9 lugs", "side factor 1e-9", "grouser 1e-7 mm", "1e6 grousers"])
def test_a_mesh_over_the_cap_is_refused_before_it_is_built(wheel, monkeypatch):
    import sandsteer.geometry.wheels as wheels

    def never(*args, **kwargs):
        raise AssertionError("the mesh was built")

    monkeypatch.setattr(wheels, "swept_profile_mesh", never)
    with pytest.raises(MeshError, match=r"more than the 2,000,000 .*--allow-large-mesh"):
        wheel.mesh()
    assert wheel.triangle_count() > 2_000_000


def test_allow_large_builds_above_the_cap(monkeypatch):
    import sandsteer.geometry.wheels as wheels

    monkeypatch.setattr(wheels, "MAX_TRIANGLES", 1000)
    with pytest.raises(MeshError, match="3,060 triangles"):
        SmoothWheel().mesh()
    assert SmoothWheel().mesh(allow_large=True).triangle_count == 3060


# --- parameter validation ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda: SpiralWheel(root_radius_m=0.06), "root_radius_m"),
        (lambda: SpiralWheel(root_radius_m=0.07), "root_radius_m"),
        (lambda: SpiralWheel(slices=7), "slices"),
        (lambda: SpiralWheel(slices=0), "slices"),
        (lambda: SpiralWheel(lugs=0), "lugs"),
        (lambda: SpiralWheel(lugs=2.0), "lugs"),
        (lambda: SpiralWheel(width_m=-0.06), "width_m"),
        (lambda: SpiralWheel(tip_radius_m=float("nan")), "tip_radius_m"),
        (lambda: SpiralWheel(segment_mm=0.0), "segment_mm"),
        (lambda: SpiralWheel(flank_fraction=1.0), "flank_fraction"),
        (lambda: SpiralWheel(flank_fraction=0.0), "flank_fraction"),
        (lambda: SpiralWheel(twist_deg=180.0), "twist_deg"),
        (lambda: SpiralWheel(steep_factor=0.0), "steep_factor"),
        (lambda: SpiralWheel(steep_factor=float("nan")), "steep_factor"),
        (lambda: SpiralWheel(side_factor=-1.0), "side_factor"),
        (lambda: SmoothWheel(width_m=-0.06), "width_m"),
        (lambda: SmoothWheel(radius_m=0.0), "radius_m"),
        (lambda: SmoothWheel(slices=3), "slices"),
        (lambda: GrouserWheel(grouser_thickness_mm=0.5e3 * 2.0 * math.pi * 0.06 / 12), "grouser_thickness_mm"),
        (lambda: GrouserWheel(grousers=0), "grousers"),
        (lambda: GrouserWheel(grouser_height_mm=-5.0), "grouser_height_mm"),
        (lambda: GrouserWheel(slices=5), "slices"),
    ],
)
def test_bad_wheel_parameters_raise_input_error_naming_them(make, words):
    with pytest.raises(InputError, match=words):
        make()


def test_thickest_valid_grousers_still_build():
    # just under the validator's limit: the rim between plates is thin but present
    limit_mm = 0.5e3 * 2.0 * math.pi * 0.06 / 12
    wheel = GrouserWheel(grouser_thickness_mm=0.99 * limit_mm)
    assert_valid_wheel_mesh(wheel.mesh(), 0.065, 0.06)


# --- the mesh entry check ----------------------------------------------------------------


@pytest.fixture(scope="module")
def good():
    mesh = SmoothWheel(segment_mm=6.0, slices=2).mesh()
    check_mesh(mesh)  # the control: every refusal below comes from the one change made
    return mesh


def test_check_refuses_nan_vertex(good):
    vertices = good.vertices.copy()
    vertices[3, 1] = np.nan
    with pytest.raises(MeshError, match="not all finite"):
        check_mesh(TriMesh(vertices, good.faces, "w"))


def test_check_refuses_infinite_vertex_through_from_arrays(good):
    vertices = good.vertices.copy()
    vertices[0, 0] = np.inf
    with pytest.raises(MeshError, match="^w: .*NaN or infinity"):
        TriMesh.from_arrays(vertices, good.faces, "w")


def test_check_refuses_zero_area_triangle_in_a_closed_mesh(good):
    # split face (a, b, c) at the midpoint m of a-b into (a, m, c), (m, b, c) and the flat
    # (b, m, a): still closed and consistently oriented, with one triangle of zero area
    a, b, c = good.faces[0]
    m = len(good.vertices)
    vertices = np.vstack([good.vertices, 0.5 * (good.vertices[a] + good.vertices[b])])
    faces = np.vstack([good.faces[1:], [[a, m, c], [m, b, c], [b, m, a]]])
    flat = TriMesh(vertices, faces, "w")
    assert flat.to_trimesh().is_watertight and flat.to_trimesh().is_winding_consistent
    assert flat.volume_m3 == pytest.approx(good.volume_m3, rel=1e-12)
    with pytest.raises(MeshError, match=r"1 degenerate \(zero-area\) triangles, e.g. face %d" % (len(faces) - 1)):
        check_mesh(flat)


def test_check_refuses_open_mesh(good):
    with pytest.raises(MeshError, match="not closed"):
        check_mesh(TriMesh(good.vertices, good.faces[1:], "w"))


def test_check_refuses_inconsistent_orientation(good):
    faces = good.faces.copy()
    faces[5] = faces[5, ::-1]
    with pytest.raises(MeshError, match="orientation is inconsistent"):
        check_mesh(TriMesh(good.vertices, faces, "w"))


def test_check_refuses_inside_out_mesh(good):
    inside_out = TriMesh(good.vertices, good.faces[:, ::-1], "w")
    assert inside_out.volume_m3 == pytest.approx(-good.volume_m3, rel=1e-12)
    with pytest.raises(MeshError, match="normals point inward"):
        check_mesh(inside_out)


@pytest.mark.parametrize("extent_m", [1e-4, 5.0])
def test_check_refuses_implausible_size(good, extent_m):
    scaled = TriMesh(good.vertices * (extent_m / good.extents_m.max()), good.faces, "w")
    with pytest.raises(MeshError, match="outside the plausible 0.001-2 m"):
        check_mesh(scaled)


@pytest.mark.parametrize("extent_m", [1.01e-3, 1.99])
def test_check_accepts_sizes_just_inside_the_limits(good, extent_m):
    check_mesh(TriMesh(good.vertices * (extent_m / good.extents_m.max()), good.faces, "w"))


def test_refined_by_triangles_scales_every_resolution_parameter():
    """``sandsteer wheel --refine K``: at least K times the triangles and about that many (a
    segment divided by sqrt(K) alone gave 7.5-7.7x for K = 8), the same wheel otherwise: slices
    times sqrt(K), the segment at least that much shorter, the ratios kept."""
    for base in (SpiralWheel(), SpiralWheel(segment_mm=2.5, slices=28, side_factor=8.0, steep_factor=0.7),
                 SmoothWheel(), GrouserWheel()):
        for factor in (0.25, 2, 4, 8, 9):
            wheel = refined_by_triangles(base, factor)
            # the count from the parameters is the mesh's (test_triangle_count_from_the_parameters...)
            ratio = wheel.triangle_count() / base.triangle_count()
            assert factor <= ratio < 1.06 * factor if factor > 1 else factor < ratio < 1.5 * factor, (base, factor, ratio)
            assert wheel.slices % 2 == 0 and wheel.slices == max(2, 2 * round(base.slices * math.sqrt(factor) / 2))
            assert 0.7 * base.segment_mm / math.sqrt(factor) < wheel.segment_mm <= base.segment_mm / math.sqrt(factor)
            assert dataclasses.replace(wheel, segment_mm=base.segment_mm, slices=base.slices) == base
    for bad in (0, -2, math.nan, True):
        with pytest.raises(InputError, match="--refine"):
            refined_by_triangles(SpiralWheel(), bad)
