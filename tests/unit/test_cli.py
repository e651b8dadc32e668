"""The command line (``sandsteer force | wheel | sinkage``), called in process through
``sandsteer.cli.main(argv)``; one test runs the real interpreter to prove the exit status.

Physics checked here is what the CLI adds or must pass through unchanged: the sign of the
drive torque, velocity mode, the model and dynamic-term switches, the media scale, mesh
import (units, axle, centre) and the static sinkage fed back into ``force``.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from sandsteer.cli import main
from tests.unit.cli_checks import assert_one_line_error
from sandsteer.geometry.wheels import SmoothWheel

LOAD_N = 7.36  # the default of `sandsteer sinkage`: a quarter of the 3 kg rover
RADIUS_M = 0.06  # tip radius of every built-in wheel (SPEC §3)
FILE_OFFSET_MM = (68.5, 69.5, 20.0)  # where the axle sits in an imported file (like SPEC's CAD file)


def run(capsys, *argv):
    """(exit status, stdout, stderr) of one in-process CLI call."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *argv):
    """The JSON object a successful ``--json`` call prints, checking it is all that is printed."""
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0, err
    assert err == ""
    assert len(out.splitlines()) == 1
    result = json.loads(out)
    assert isinstance(result, dict)
    return result


def assert_same_vector(actual, expected, rel):
    """|actual - expected| <= rel |expected| (componentwise relative checks fail on zero components)."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert np.linalg.norm(actual - expected) <= rel * np.linalg.norm(expected), (actual, expected)


# --- bad input ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory):
    """A folder of broken inputs, each named for its defect."""
    d = tmp_path_factory.mktemp("bad")
    (d / "x.stl").write_bytes(np.random.default_rng(7).integers(0, 256, 400, dtype=np.uint8).tobytes())
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    trimesh.Trimesh(box.vertices, box.faces[1:], process=False).export(d / "open.stl")
    (d / "nan.stl").write_text(
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\nvertex nan 0.1 0\n"
        "endloop\nendfacet\nendsolid t\n"
    )
    (d / "unknown_key.toml").write_text("zeta_N_per_m3 = 2.0e6\nzeta_per_cm3 = 2.0\n")
    (d / "invalid.toml").write_text("zeta_N_per_m3 = [2.0e6\n")
    names = ("A00", "A10", "B11", "B01", "B-11", "C11", "C01", "C-11", "D10")
    (d / "text_coefficients.toml").write_text("[li_coefficients]\n" + "".join(f'"{n}" = "x"\n' for n in names))
    (d / "folder.stl").mkdir()
    (d / "folder.toml").mkdir()
    return d


BAD_INPUT = {
    "missing mesh": (["force", "--wheel", "{d}/missing.stl"], "no such file"),
    # random bytes: the message said "ModuleNotFoundError: No module named 'charset_normalizer'"
    "not a mesh": (["force", "--wheel", "{d}/x.stl"], "x.stl: no triangles could be read (not a valid STL file"),
    "a folder as the mesh": (["force", "--wheel", "{d}/folder.stl"], "folder.stl: is a folder"),
    "a folder as the medium": (["force", "--wheel", "smooth", "--medium", "{d}/folder.toml"], "is a folder"),
    "open mesh": (["force", "--wheel", "{d}/open.stl"], "not closed"),
    "NaN vertex": (["force", "--wheel", "{d}/nan.stl"], "not all finite"),
    "unknown model": (["force", "--wheel", "smooth", "--model", "rft2d"], "unknown force model"),
    "unknown medium": (["force", "--wheel", "smooth", "--medium", "quicksand"], "unknown medium"),
    "unknown TOML key": (["force", "--wheel", "smooth", "--medium", "{d}/unknown_key.toml"], "zeta_per_cm3"),
    "invalid TOML": (["force", "--wheel", "smooth", "--medium", "{d}/invalid.toml"], "not valid TOML"),
    "text coefficients": (["force", "--wheel", "smooth", "--medium", "{d}/text_coefficients.toml"],
                          "li_coefficients"),
    "negative sinkage": (["force", "--wheel", "smooth", "--sinkage-mm", "-1"], "--sinkage-mm"),
    "NaN sinkage": (["force", "--wheel", "smooth", "--sinkage-mm", "nan"], "--sinkage-mm"),
    "negative scale": (["force", "--wheel", "smooth", "--scale", "-1e6"], "--scale"),
    "zero scale": (["force", "--wheel", "smooth", "--scale", "0"], "--scale"),
    "slip and velocity": (["force", "--wheel", "smooth", "--slip", "0.2", "--vx-mm-s", "30"], "--slip"),
    "unknown flag": (["force", "--wheel", "smooth", "--bogus", "8"], "--bogus"),
    "no command": ([], "command"),
    "bad --set value": (["wheel", "--set", "lugs=abc", "--no-check"], "lugs"),
    "unknown --set field": (["wheel", "--type", "smooth", "--set", "lugs=6", "--no-check"], "lugs"),
    "--set for a file": (["wheel", "--wheel", "{d}/open.stl", "--set", "lugs=6"], "--set"),
    "export not STL": (["wheel", "--type", "smooth", "--no-check", "--export", "{d}/out.txt"], ".stl"),
    "export to a missing folder": (["wheel", "--type", "smooth", "--no-check", "--export", "{d}/no/out.stl"],
                                   "does not exist"),
    "too heavy": (["sinkage", "--wheel", "smooth", "--load-n", "1e6"], "deeper than its radius"),
    # a mesh over the triangle cap is refused before it is built (it grew to 3.7 GB in 90 s)
    "mesh over the triangle cap": (["wheel", "--type", "smooth", "--set", "segment_mm=0.01", "--set", "slices=2000"],
                                   "at least 150,800,000 triangles, more than the 2,000,000"),
    "resolution check over the cap": (["wheel", "--type", "smooth", "--set", "segment_mm=0.1", "--set", "slices=40"],
                                      "--no-check skips it"),
    # values that made a non-finite result are refused with the accepted range (README)
    "sinkage beyond the wheel": (["force", "--wheel", "smooth", "--sinkage-mm", "1e308", "--json"],
                                 "--sinkage-mm 1e+308: outside 0-120 mm"),
    "rpm beyond 600": (["force", "--wheel", "smooth", "--rpm", "1e308", "--json"], "--rpm"),
    "slip beyond 1": (["force", "--wheel", "smooth", "--slip", "1e300", "--json"], "--slip"),
    "speed beyond 10 m/s": (["force", "--wheel", "smooth", "--vx-mm-s", "1e308", "--json"], "--vx-mm-s"),
    "scale beyond 1e9": (["force", "--wheel", "smooth", "--scale", "1e300", "--json"], "--scale"),
    "sinkage rpm beyond 600": (["sinkage", "--wheel", "smooth", "--rpm", "1e308", "--json"], "--rpm"),
}


@pytest.mark.parametrize("argv, fragment", BAD_INPUT.values(), ids=BAD_INPUT.keys())
def test_bad_input_is_one_line_and_exit_2(capsys, bad_files, argv, fragment):
    code, out, err = run(capsys, *[a.format(d=bad_files) for a in argv])
    assert_one_line_error(code, out, err)
    assert fragment in err


def test_allow_large_mesh_lifts_the_triangle_cap(capsys, monkeypatch):
    import sandsteer.geometry.wheels as wheels
    import sandsteer.limits as limits

    monkeypatch.setattr(wheels, "MAX_TRIANGLES", 1000)
    monkeypatch.setattr(limits, "MAX_TRIANGLES", 1000)
    code, out, err = run(capsys, "wheel", "--type", "smooth", "--no-check")
    assert_one_line_error(code, out, err)
    assert "3,060 triangles, more than the 1,000" in err and "--allow-large-mesh" in err
    result = run_json(capsys, "wheel", "--type", "smooth", "--no-check", "--allow-large-mesh")
    assert result["triangles"] == 3060


def test_input_files_over_the_size_cap_are_refused_before_they_are_read(capsys, monkeypatch, tmp_path):
    import sandsteer.limits as limits

    big = tmp_path / "big.toml"  # 3 MiB of comments: above the 2 MiB TOML cap as shipped
    big.write_text("# padding\n" * 300_000 + "zeta_N_per_m3 = 2.0e6\n", encoding="utf-8")
    code, out, err = run(capsys, "force", "--wheel", "smooth", "--medium", big)
    assert_one_line_error(code, out, err)
    assert "big.toml: 2.9 MiB, larger than the 2 MiB" in err
    stl = tmp_path / "wheel.stl"
    SmoothWheel().mesh().to_trimesh().export(stl)
    monkeypatch.setitem(limits.FILE_SIZE_LIMITS, "mesh", 1000)
    code, out, err = run(capsys, "force", "--wheel", stl)
    assert_one_line_error(code, out, err)
    assert "wheel.stl" in err and "larger than" in err


EXPORT_FAILURES = {
    "not STL": (["--type", "smooth"], "out.txt"),
    "bad --set": (["--set", "lugs=abc"], "out.stl"),
    "path is a folder": (["--type", "smooth"], "folder.stl"),
}


@pytest.mark.parametrize("flags, name", EXPORT_FAILURES.values(), ids=EXPORT_FAILURES.keys())
def test_failing_export_leaves_no_file(capsys, tmp_path, flags, name):
    (tmp_path / "folder.stl").mkdir()
    code, out, err = run(capsys, "wheel", *flags, "--no-check", "--export", tmp_path / name)
    assert_one_line_error(code, out, err)
    assert [p.name for p in tmp_path.iterdir()] == ["folder.stl"]  # no output, no temporary file
    assert not any((tmp_path / "folder.stl").iterdir())


def test_console_script_exit_status_and_stderr(tmp_path):
    """The real interpreter: exit status 2 and one line, with trimesh and Numba loaded."""
    bad = tmp_path / "x.stl"
    bad.write_bytes(b"\x00\xff not a mesh \x13" * 30)
    proc = subprocess.run([sys.executable, "-m", "sandsteer", "force", "--wheel", str(bad)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert len(proc.stderr.splitlines()) == 1, proc.stderr
    assert proc.stderr.startswith(f"sandsteer: error: mesh file {bad}")
    assert "Traceback" not in proc.stderr and "Warning" not in proc.stderr


# --- sandsteer force -------------------------------------------------------------------------


@pytest.mark.parametrize("wheel_flags", [[], ["--wheel", "smooth"]], ids=["spiral (default)", "smooth"])
def test_force_json_and_drive_torque_sign(capsys, wheel_flags):
    r = run_json(capsys, "force", *wheel_flags)
    assert {"force_N", "moment_Nm", "drive_torque_Nm", "triangles", "buried_triangles", "model",
            "medium"} <= set(r)
    assert len(r["force_N"]) == 3 and len(r["moment_Nm"]) == 3
    assert (r["model"], r["medium"]) == ("drfm", "quartz_sand")
    assert 0 < r["buried_triangles"] < r["triangles"]
    # driven forward at slip 0.2 the sand resists the spin: moment about +y (axle, left) is negative
    # and the motor supplies a positive torque (SPEC §4 step 5)
    assert r["moment_Nm"][1] < 0
    assert r["drive_torque_Nm"] == -r["moment_Nm"][1] > 0
    assert r["force_N"][2] > 0  # the sand carries the wheel
    fx, fy, fz = r["force_N"]
    assert abs(fy) < 1e-9 * fz  # a symmetric wheel rolling straight feels no side force


def test_force_text_output_reports_the_same_wrench(capsys):
    r = run_json(capsys, "force", "--wheel", "smooth")
    code, out, err = run(capsys, "force", "--wheel", "smooth")
    assert code == 0 and err == ""
    assert f"{r['drive_torque_Nm']:+.6g} N m" in out
    assert f"{r['force_N'][2]:+.6g}" in out


def test_force_text_shows_round_off_components_as_zero(capsys):
    """A mirrored spiral wheel rolling straight: F_y, M_x and M_z are round-off (1e-17 of the
    N-sized components), printed as 0, not as +3.95768e-17; the JSON keeps the raw numbers."""
    r = run_json(capsys, "force", "--wheel", "spiral")
    fx, fy, fz = r["force_N"]
    assert 0 < abs(fy) < 1e-12 * abs(fz)  # the round-off is there
    code, out, err = run(capsys, "force", "--wheel", "spiral")
    assert code == 0 and err == ""
    lines = dict(line.split(None, 1) for line in out.splitlines() if line.startswith(("force ", "moment ")))
    assert lines["force"] == f"({fx:+.6g}, +0, {fz:+.6g}) N"
    assert lines["moment"] == f"(+0, {r['moment_Nm'][1]:+.6g}, +0) N m"
    assert "e-1" not in out


def test_velocity_mode_drag_opposes_motion(capsys):
    """Dragged forward at 30 mm/s without spinning: the drag -x acts at the bottom of the wheel,
    r = (0, 0, -R), so M = r x F has M_y = r_z F_x - r_x F_z = (-R)(F_x) > 0 from the drag; the
    lift acts ahead of the axle (leading half, r_x > 0) and takes some of it back, so
    0 < M_y < R |F_x|."""
    r = run_json(capsys, "force", "--wheel", "smooth", "--vx-mm-s", "30", "--rpm", "0")
    fx, fy, fz = r["force_N"]
    assert fx < 0
    assert fz > 0
    assert abs(fy) < 1e-9 * fz
    assert 0 < r["moment_Nm"][1] < RADIUS_M * abs(fx)
    assert r["slip"] is None
    assert r["velocity_mm_s"] == [30.0, 0.0, 0.0]


def test_model_and_dynamic_switches_change_the_numbers(capsys):
    drfm = run_json(capsys, "force", "--wheel", "smooth")
    static = run_json(capsys, "force", "--wheel", "smooth", "--no-dynamic")
    rft3d = run_json(capsys, "force", "--wheel", "smooth", "--model", "rft3d")
    assert (rft3d["model"], static["dynamic"], drfm["dynamic"]) == ("rft3d", False, True)
    assert rft3d["scale_N_per_m3"] == pytest.approx(1.31e6, rel=0.01)  # xi_n of quartz sand (SPEC §4.4)
    f_drfm, f_static, f_rft3d = (np.array(r["force_N"]) for r in (drfm, static, rft3d))
    assert np.linalg.norm(f_rft3d - f_drfm) > 0.01 * np.linalg.norm(f_drfm)
    # the dynamic term is there, and tiny at a rim speed of 3 cm/s (SPEC §4.3: ~1e-4)
    change = np.linalg.norm(f_drfm - f_static) / np.linalg.norm(f_drfm)
    assert 0 < change < 1e-3
    assert 0 < abs(drfm["drive_torque_Nm"] - static["drive_torque_Nm"]) < 1e-3 * static["drive_torque_Nm"]


@pytest.fixture
def zeta_2e6_toml(tmp_path):
    path = tmp_path / "denser.toml"
    path.write_text("zeta_N_per_m3 = 2.0e6\n")  # everything else from quartz_sand (the default base)
    return path


@pytest.mark.parametrize("wheel", ["smooth", "spiral"])
def test_quasi_static_force_is_linear_in_the_scale(capsys, zeta_2e6_toml, wheel):
    base = run_json(capsys, "force", "--wheel", wheel, "--no-dynamic")
    from_file = run_json(capsys, "force", "--wheel", wheel, "--no-dynamic", "--medium", zeta_2e6_toml)
    from_flag = run_json(capsys, "force", "--wheel", wheel, "--no-dynamic", "--scale", "2e6")
    for r in (from_file, from_flag):
        assert r["scale_N_per_m3"] == 2.0e6
        assert_same_vector(r["force_N"], 2.0 * np.array(base["force_N"]), 1e-12)
        assert_same_vector(r["moment_Nm"], 2.0 * np.array(base["moment_Nm"]), 1e-12)
    assert from_file["buried_triangles"] == base["buried_triangles"]


def test_rft3d_scale_flag_sets_xi_n(capsys):
    base = run_json(capsys, "force", "--wheel", "smooth", "--no-dynamic", "--model", "rft3d")
    doubled = run_json(capsys, "force", "--wheel", "smooth", "--no-dynamic", "--model", "rft3d",
                       "--scale", repr(2.0 * base["scale_N_per_m3"]))
    assert_same_vector(doubled["force_N"], 2.0 * np.array(base["force_N"]), 1e-12)


def test_dynamic_term_does_not_scale_with_zeta(capsys, zeta_2e6_toml):
    base = np.array(run_json(capsys, "force", "--wheel", "smooth")["force_N"])
    base_static = np.array(run_json(capsys, "force", "--wheel", "smooth", "--no-dynamic")["force_N"])
    dense = np.array(run_json(capsys, "force", "--wheel", "smooth", "--medium", zeta_2e6_toml)["force_N"])
    # F = zeta * Q + D: doubling zeta adds Q once more and leaves the dynamic part D alone
    assert_same_vector(dense - base, base_static, 1e-9)


# --- mesh import through the CLI ----------------------------------------------------------


def file_from_body(vertices_m, units_per_m, offset):
    """File coordinates of a body-frame mesh for a file with its axle along z: the CLI maps file
    (x, y, z) onto body (z, x, y) (a proper rotation, so windings stay outward)."""
    v = np.asarray(vertices_m)
    return np.column_stack([v[:, 2], v[:, 0], v[:, 1]]) * units_per_m + np.asarray(offset)


def export_as_mm_axle_z(capsys, tmp_path, flags, name):
    """Export a built-in wheel through the CLI, then write it in mm with its axle along z and the
    axle at FILE_OFFSET_MM; returns (metres file, mm file)."""
    metres = tmp_path / f"{name}_m.stl"
    code, out, err = run(capsys, "wheel", *flags, "--no-check", "--export", metres)
    assert code == 0, err
    tm = trimesh.load(metres, process=False)
    mm = tmp_path / f"{name}_mm.stl"
    trimesh.Trimesh(file_from_body(tm.vertices, 1e3, FILE_OFFSET_MM), tm.faces, process=False).export(mm)
    return metres, mm


def test_import_with_units_axle_and_centre_reproduces_built_in_smooth(capsys, tmp_path):
    _, mm = export_as_mm_axle_z(capsys, tmp_path, ["--type", "smooth"], "smooth")
    ref = run_json(capsys, "force", "--wheel", "smooth")
    imported = run_json(capsys, "force", "--wheel", mm, "--mesh-units", "mm", "--axle", "z",
                        "--centre-mm", *FILE_OFFSET_MM)
    assert imported["triangles"] == ref["triangles"]
    assert imported["buried_triangles"] == ref["buried_triangles"]
    # binary STL stores float32: ~1e-8 relative in the coordinates
    assert_same_vector(imported["force_N"], ref["force_N"], 1e-6)
    assert_same_vector(imported["moment_Nm"], ref["moment_Nm"], 1e-6)


def test_import_default_centre_is_the_bounding_box_centre(capsys, tmp_path):
    """The smooth wheel's profile has an odd number of points, so its bounding box is centred
    a few micrometres off the axle; the default centre must be that box centre exactly."""
    _, mm = export_as_mm_axle_z(capsys, tmp_path, ["--type", "smooth"], "smooth")
    v = trimesh.load(mm, process=False).vertices
    box_centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
    flags = ["--wheel", mm, "--mesh-units", "mm", "--axle", "z"]
    default = run_json(capsys, "force", *flags)
    explicit = run_json(capsys, "force", *flags, "--centre-mm", *map(repr, box_centre.tolist()))
    assert explicit["force_N"] == default["force_N"]
    assert explicit["moment_Nm"] == default["moment_Nm"]


def test_import_default_centre_reproduces_built_in_spiral(capsys, tmp_path):
    """Six lugs: the bounding box of the spiral wheel is centred on its axle, so the default
    centre of an imported copy is the axle."""
    _, mm = export_as_mm_axle_z(capsys, tmp_path, [], "spiral")
    v = trimesh.load(mm, process=False).vertices
    np.testing.assert_allclose(0.5 * (v.min(axis=0) + v.max(axis=0)), FILE_OFFSET_MM, rtol=0, atol=1e-5)
    ref = run_json(capsys, "force")
    imported = run_json(capsys, "force", "--wheel", mm, "--mesh-units", "mm", "--axle", "z")
    assert imported["triangles"] == ref["triangles"]
    # STL stores float32: the normals of millimetre triangles carry a few 1e-6 of rounding, which
    # the leading ramp turns into force in proportion (1.1e-6 of |F| measured; the sharp rule,
    # a switch, did not see it)
    assert_same_vector(imported["force_N"], ref["force_N"], 5e-6)
    assert_same_vector(imported["moment_Nm"], ref["moment_Nm"], 5e-6)


def test_import_centre_flag_places_an_off_centre_axle(capsys, tmp_path):
    """Five lugs: the bounding box is not centred on the axle (by about a millimetre). Only
    --centre-mm at the true axle reproduces the wheel as generated."""
    metres, mm = export_as_mm_axle_z(capsys, tmp_path, ["--set", "lugs=5"], "five_lugs")
    v = trimesh.load(mm, process=False).vertices
    assert np.linalg.norm(0.5 * (v.min(axis=0) + v.max(axis=0)) - FILE_OFFSET_MM) > 0.5  # mm
    as_generated = run_json(capsys, "force", "--wheel", metres, "--centre-mm", 0, 0, 0)
    flags = ["--wheel", mm, "--mesh-units", "mm", "--axle", "z"]
    placed = run_json(capsys, "force", *flags, "--centre-mm", *FILE_OFFSET_MM)
    box_centred = run_json(capsys, "force", *flags)
    assert_same_vector(placed["force_N"], as_generated["force_N"], 1e-6)
    assert_same_vector(placed["moment_Nm"], as_generated["moment_Nm"], 1e-6)
    assert np.linalg.norm(np.subtract(box_centred["moment_Nm"], as_generated["moment_Nm"])) > (
        1e-3 * np.linalg.norm(as_generated["moment_Nm"]))


# --- sandsteer wheel / sinkage ----------------------------------------------------------------


def test_wheel_smooth_report(capsys):
    r = run_json(capsys, "wheel", "--type", "smooth")
    assert r["wheel"] == "smooth wheel"
    assert r["triangles"] == SmoothWheel().mesh().triangle_count
    assert r["outer_radius_m"] == pytest.approx(RADIUS_M, rel=1e-9)
    assert r["width_m"] == pytest.approx(0.06, rel=1e-9)
    # a closed cylinder, faceted: slightly less than pi R^2 w
    assert 0.99 * math.pi * RADIUS_M**2 * 0.06 < r["volume_m3"] < math.pi * RADIUS_M**2 * 0.06
    check = r["resolution_check"]
    assert check["converged"] is True
    assert abs(check["change_force_z"]) <= 0.01 and abs(check["change_moment_y"]) <= 0.01
    assert check["refined_triangles"] > 3 * r["triangles"]
    assert r["exported"] is None


def test_wheel_spiral_default_report_and_check(capsys):
    r = run_json(capsys, "wheel")
    assert r["wheel"] == "spiral wheel"
    assert r["parameters"]["lugs"] == 6 and r["parameters"]["mirrored"] is True
    assert r["outer_radius_m"] == pytest.approx(RADIUS_M, rel=1e-9)
    assert r["width_m"] == pytest.approx(0.06, rel=1e-9)
    check = r["resolution_check"]
    assert check["converged"] is True
    assert abs(check["change_force_z"]) <= 0.01 and abs(check["change_moment_y"]) <= 0.01
    assert 3 * r["triangles"] < check["refined_triangles"] < 5 * r["triangles"]


def test_wheel_set_changes_the_generator(capsys):
    r = run_json(capsys, "wheel", "--set", "lugs=8", "--set", "twist_deg=20", "--set", "mirrored=false",
                 "--no-check")
    assert (r["parameters"]["lugs"], r["parameters"]["twist_deg"], r["parameters"]["mirrored"]) == (8, 20.0, False)
    assert r["resolution_check"] is None


def test_static_sinkage_carries_the_load(capsys):
    r = run_json(capsys, "sinkage", "--wheel", "smooth")
    assert r["load_N"] == LOAD_N
    assert 0 < r["sinkage_mm"] < RADIUS_M * 1e3
    # rpm 0: the wheel is at rest and presses straight down (SPEC §4 step 2), as in `sinkage`
    f = run_json(capsys, "force", "--wheel", "smooth", "--sinkage-mm", repr(r["sinkage_mm"]), "--rpm", "0",
                 "--slip", "0", "--no-dynamic")
    assert f["velocity_mm_s"] == [0.0, 0.0, 0.0]
    assert f["force_N"][2] == pytest.approx(LOAD_N, rel=1e-6)


def test_static_sinkage_grows_with_load_and_shrinks_with_scale(capsys, zeta_2e6_toml):
    light = run_json(capsys, "sinkage", "--wheel", "smooth")["sinkage_mm"]
    heavy = run_json(capsys, "sinkage", "--wheel", "smooth", "--load-n", 2 * LOAD_N)["sinkage_mm"]
    dense = run_json(capsys, "sinkage", "--wheel", "smooth", "--medium", zeta_2e6_toml)["sinkage_mm"]
    assert dense < light < heavy


@pytest.mark.parametrize("args", [["simulate", "--print-rover"], ["wheel", "--type", "smooth", "--no-check", "--json"]])
def test_a_reader_that_leaves_early_ends_the_command_quietly(args):
    import subprocess
    import sys

    # stdout's reader closes its end before anything is written, as `| head -0` would
    proc = subprocess.Popen([sys.executable, "-m", "sandsteer", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stdout.close()
    with proc.stderr:
        err = proc.stderr.read()
    assert proc.wait(timeout=120) == 141  # 128 + SIGPIPE, as a shell tool ends
    assert "Traceback" not in err and "BrokenPipeError" not in err, err


# --- start-up --------------------------------------------------------------------------------

HEAVY = ("numpy", "numba", "pandas", "matplotlib", "trimesh", "distributed", "scipy")


def _modules_after(argv):
    """(exit status, stderr, heavy packages imported) of ``main(argv)`` in a fresh interpreter."""
    code = ("import json, sys; from sandsteer.cli import main; status = main(sys.argv[1:]); "
            f"print(json.dumps([status, [m for m in {HEAVY!r} if m in sys.modules]]), file=sys.stdout)")
    proc = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=120)
    status, heavy = json.loads(proc.stdout.splitlines()[-1])
    return status, proc.stderr, heavy


@pytest.mark.parametrize("argv, fragment", [
    (["simulate", "--group", "G9"], "unknown group 'G9'"),
    (["simulate", "--group", "G3", "--rpm", "6", "6", "6", "6"], "--group sets steering and speeds"),
    (["simulate", "--ratios", "1", "1", "1", "--rpm", "6", "6", "6", "6"], "--rpm or as --ratios"),
    (["report", "no/such/folder", "--out", "no/such/report"], "no such folder"),
], ids=["unknown group", "group and speeds", "rpm and ratios", "missing report folder"])
def test_flags_are_refused_before_the_heavy_imports(argv, fragment):
    status, err, heavy = _modules_after(argv)
    assert status == 2 and len(err.splitlines()) == 1 and fragment in err, err
    assert heavy == []


def test_version_is_the_installed_one_and_imports_nothing_heavy():
    from importlib.metadata import version

    proc = subprocess.run([sys.executable, "-m", "sandsteer", "--version"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0 and proc.stderr == ""
    assert proc.stdout == f"sandsteer {version('sandsteer')}\n"
    status, err, heavy = _modules_after(["--version"])
    assert status == 0 and err == "" and heavy == []


@pytest.mark.parametrize("argv", [["--help"], ["simulate", "--help"], ["optimize", "--help"]])
def test_help_builds_every_command_without_the_heavy_imports(argv):
    """The whole parser and command table (every group module) is built for --help without
    NumPy, Numba, pandas, Dask or Matplotlib: the commands import them when they run."""
    status, err, heavy = _modules_after(argv)
    assert status == 0 and err == "" and heavy == []


def test_stdout_on_a_full_disk_is_one_line_and_exit_1():
    """/dev/full refuses every write with ENOSPC, as a full disk does."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "sandsteer", "simulate", "--print-rover"], stdout=full,
                              stderr=subprocess.PIPE, text=True, timeout=120)
    assert proc.returncode == 1
    assert proc.stderr == "sandsteer: error: no space left on the device (writing the output)\n"


def test_the_wheel_flags_name_the_library_generators():
    """--type and --wheel know the built-in wheels by name without importing NumPy: the names
    are the generators of geometry.wheels.WHEEL_TYPES."""
    from sandsteer.cli.wheel import WHEEL_TYPE_NAMES
    from sandsteer.geometry.wheels import WHEEL_TYPES

    assert sorted(WHEEL_TYPE_NAMES) == sorted(WHEEL_TYPES)


def test_the_quadrature_flag_defaults_to_the_library_default():
    """--quadrature's default and choices, kept in the light flag module, are force's."""
    from sandsteer.cli import flags
    from sandsteer.force import DEFAULT_QUADRATURE, QUADRATURES

    assert flags.DEFAULT_QUADRATURE == DEFAULT_QUADRATURE == "clipped"
    parser = flags.Parser(prog="t")
    flags.add_ramp_flags(parser)
    action = next(a for a in parser._actions if "--quadrature" in a.option_strings)
    assert action.default == DEFAULT_QUADRATURE and sorted(action.choices) == sorted(QUADRATURES)


def test_print_rover_needs_no_simulator():
    status, err, heavy = _modules_after(["simulate", "--print-rover"])
    assert status == 0 and err == ""
    assert heavy == ["numpy"]  # the rover record's arrays; no mesh is built, read or checked


def test_wheel_refine_exports_the_same_wheel_with_more_triangles(capsys, tmp_path):
    """--refine K writes the built-in wheel with about K times the triangles, for --wheel FILE."""
    base = run_json(capsys, "wheel", "--type", "smooth", "--no-check")
    out = tmp_path / "smooth_x4.stl"
    fine = run_json(capsys, "wheel", "--type", "smooth", "--refine", 4, "--export", out, "--no-check")
    assert 3.0 < fine["triangles"] / base["triangles"] < 5.0
    assert fine["outer_radius_m"] == pytest.approx(base["outer_radius_m"], rel=1e-9)
    assert len(trimesh.load(out, process=False).faces) == fine["triangles"]
    code, _, err = run(capsys, "wheel", "--wheel", out, "--refine", 2)
    assert code == 2 and "--refine applies to built-in wheels only" in err
