"""Mesh files (SPEC §3): export_stl and load_mesh with units, axle and centre, and the entry
check on imported meshes (closed, consistently outward, finite, plausible size)."""

import os
import stat

import numpy as np
import pytest
import trimesh

from sandsteer.errors import InputError, MeshError
from sandsteer.geometry.io import export_stl, load_mesh
from sandsteer.geometry.wheels import WHEEL_TYPES, SmoothWheel, SpiralWheel

#: Binary STL stores float32: a coordinate is off by at most half an ulp, 2^-24 relative.
FLOAT32_HALF_ULP = 2.0**-24


@pytest.fixture(scope="module")
def smooth():
    return SmoothWheel().mesh()


def write(tmp_path, name, vertices, faces):
    path = tmp_path / name
    trimesh.Trimesh(vertices, faces, process=False).export(path)
    return path


def assert_same_triangles(loaded, mesh, coordinate_error_m):
    """Triangle by triangle (file formats keep the face order): centroids within the coordinate
    error, areas within what that error can do to a triangle (perimeter x error)."""
    assert loaded.triangle_count == mesh.triangle_count
    np.testing.assert_allclose(loaded.centroids, mesh.centroids, rtol=0, atol=coordinate_error_m)
    corners = mesh.vertices[mesh.faces]
    perimeter = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).sum(axis=1)
    assert np.all(np.abs(loaded.areas - mesh.areas) <= 2.0 * perimeter * coordinate_error_m)
    np.testing.assert_allclose(loaded.volume_m3, mesh.volume_m3, rtol=1e-6)


@pytest.mark.parametrize("name", sorted(WHEEL_TYPES))
def test_generated_wheels_round_trip_through_stl(tmp_path, name):
    mesh = WHEEL_TYPES[name]().mesh()
    path = tmp_path / f"{name}.stl"
    export_stl(mesh, path)
    loaded = load_mesh(path, "m", "y", centre_mm=(0.0, 0.0, 0.0))
    assert_same_triangles(loaded, mesh, FLOAT32_HALF_ULP * np.abs(mesh.vertices).max())
    np.testing.assert_allclose(loaded.normals, mesh.normals, rtol=0, atol=1e-4)


def test_default_centre_is_the_bounding_box_centre(tmp_path):
    """Five lugs: the box is off the axle; loading without a centre puts the box centre at 0."""
    mesh = SpiralWheel(lugs=5).mesh()
    path = tmp_path / "five.stl"
    export_stl(mesh, path)
    box_centre = 0.5 * (mesh.vertices.min(axis=0) + mesh.vertices.max(axis=0))
    assert np.linalg.norm(box_centre) > 5e-4
    loaded = load_mesh(path)
    np.testing.assert_allclose(loaded.vertices.min(axis=0), -loaded.vertices.max(axis=0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(loaded.centroids, mesh.centroids - box_centre, rtol=0, atol=1e-8)


@pytest.mark.parametrize("axle, body_from_file", [
    ("y", lambda v: v),
    ("z", lambda v: v[:, [1, 2, 0]]),  # body (x, y, z) = file (y, z, x)
    ("x", lambda v: v[:, [2, 0, 1]]),  # body (x, y, z) = file (z, x, y)
])
def test_units_axle_and_centre_map_the_file_onto_the_body_frame(tmp_path, axle, body_from_file):
    """A single-sided twisted wheel has a handedness: a mirror image would show up here."""
    mesh = SpiralWheel(mirrored=False).mesh()
    file_from_body = {"y": [0, 1, 2], "z": [2, 0, 1], "x": [1, 2, 0]}[axle]
    offset_mm = np.array([68.5, 69.5, 20.0])
    file_mm = mesh.vertices[:, file_from_body] * 1e3 + offset_mm
    np.testing.assert_array_equal(body_from_file(mesh.vertices[:, file_from_body]), mesh.vertices)
    path = write(tmp_path, "w.obj", file_mm, mesh.faces)  # text, 8 decimals of a millimetre
    loaded = load_mesh(path, "mm", axle, centre_mm=offset_mm)
    assert_same_triangles(loaded, mesh, 1e-10)
    assert loaded.width_m == pytest.approx(0.06, rel=1e-6)


def test_inside_out_mesh_is_turned_outward(tmp_path, smooth):
    path = write(tmp_path, "inside_out.stl", smooth.vertices, smooth.faces[:, ::-1])
    loaded = load_mesh(path, centre_mm=(0, 0, 0))
    assert loaded.volume_m3 > 0
    assert loaded.volume_m3 == pytest.approx(smooth.volume_m3, rel=1e-6)
    np.testing.assert_allclose(loaded.normals, smooth.normals, rtol=0, atol=1e-4)


@pytest.mark.parametrize("inside_out", [False, True], ids=["outward", "inside-out"])
def test_inconsistent_winding_is_refused(tmp_path, smooth, inside_out):
    faces = smooth.faces[:, ::-1].copy() if inside_out else smooth.faces.copy()
    faces[17] = faces[17, ::-1]
    path = write(tmp_path, "one_flipped.stl", smooth.vertices, faces)
    with pytest.raises(MeshError, match="orientation is inconsistent"):
        load_mesh(path)


def test_open_mesh_is_refused(tmp_path, smooth):
    path = write(tmp_path, "open.stl", smooth.vertices, smooth.faces[1:])
    with pytest.raises(MeshError, match="not closed"):
        load_mesh(path)


def test_wrong_units_are_refused_naming_units(tmp_path, smooth):
    path = tmp_path / "metres.stl"
    export_stl(smooth, path)  # metres; declared mm it would be a 0.12 mm wheel
    with pytest.raises(MeshError, match="units") as info:
        load_mesh(path, mesh_units="mm")
    assert "0.00012 m" in str(info.value)
    assert load_mesh(path, mesh_units="m").width_m == pytest.approx(0.06, rel=1e-6)


@pytest.mark.parametrize("suffix", ["stl", "obj"])
def test_one_nan_vertex_is_named_not_dropped(tmp_path, smooth, suffix):
    """trimesh's processing drops triangles with NaN corners; the check must see the NaN itself,
    not the hole that dropping leaves."""
    vertices = smooth.vertices.copy()
    vertices[3, 0] = np.nan
    tm = trimesh.Trimesh(vertices, smooth.faces, process=False)
    text = trimesh.exchange.stl.export_stl_ascii(tm) if suffix == "stl" else tm.export(file_type="obj")
    assert "nan" in text
    path = tmp_path / f"nan.{suffix}"
    path.write_text(text)
    with pytest.raises(MeshError, match="not all finite"):
        load_mesh(path)


@pytest.mark.parametrize("suffix", ["obj", "ply"])
def test_obj_and_ply_load(tmp_path, smooth, suffix):
    path = write(tmp_path, f"wheel.{suffix}", smooth.vertices, smooth.faces)
    loaded = load_mesh(path, centre_mm=(0, 0, 0))
    assert_same_triangles(loaded, smooth, 1e-8)  # OBJ is text with 8 decimals
    assert loaded.name == f"mesh file {path}"


@pytest.mark.parametrize("name, content, message", [
    ("missing.stl", None, "no such file"),
    ("wheel.txt", "solid x\nendsolid x\n", "unsupported type"),
    ("empty.stl", "solid x\nendsolid x\n", "no triangles could be read"),
])
def test_unreadable_files_are_input_errors(tmp_path, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    with pytest.raises(InputError, match=message):
        load_mesh(path)


@pytest.mark.parametrize("kwargs, message", [({"mesh_units": "cm"}, "mesh units"), ({"axle": "w"}, "axle")])
def test_bad_import_options(tmp_path, smooth, kwargs, message):
    path = tmp_path / "w.stl"
    export_stl(smooth, path)
    with pytest.raises(InputError, match=message):
        load_mesh(path, **kwargs)


def test_export_is_atomic_and_leaves_nothing_on_failure(tmp_path, smooth, monkeypatch):
    path = tmp_path / "w.stl"
    with pytest.raises(InputError, match="must end in .stl"):
        export_stl(smooth, tmp_path / "w.txt")
    (tmp_path / "folder.stl").mkdir()
    with pytest.raises(InputError, match="cannot be written"):
        export_stl(smooth, tmp_path / "folder.stl")

    def interrupted(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        export_stl(smooth, path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder.stl"]


def test_export_overwrites_with_an_ordinary_file_mode(tmp_path, smooth):
    path = tmp_path / "w.stl"
    path.write_text("old")
    old_umask = os.umask(0o022)
    try:
        export_stl(smooth, path)
    finally:
        os.umask(old_umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644  # not mkstemp's private 0600
    assert load_mesh(path, centre_mm=(0, 0, 0)).triangle_count == smooth.triangle_count
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.stl"]
