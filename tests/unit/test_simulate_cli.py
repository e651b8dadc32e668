"""``sandsteer simulate`` through ``sandsteer.cli.main(argv)`` (SPEC §5–§7 at the edge).

Every run uses a coarse spiral wheel (4 mm segments, 4 slices) from a rover TOML and, where a
whole arc is not needed, a 2 s duration, so the file runs in seconds. Physics is checked
elsewhere; here: the flags reach the simulation unchanged (ratios vs RPM, groups vs explicit
commands, duration, sampling, model, raw contact), the JSON and the output files agree, and
bad input ends in one stderr line, exit 2, nothing on stdout and no files written.
"""

import errno
import io
import json
import math
import os
import re
import sys
import tomllib

import numpy as np
import pandas as pd
import pytest

from sandsteer.cli import main
from sandsteer.geometry.wheels import SpiralWheel
from sandsteer.integration import DEFAULT_INTEGRATION
from sandsteer.rover.spec import RoverSpec, load_rover
from tests.unit.cli_checks import assert_one_line_error

COARSE_WHEEL = '[wheel]\ntype = "spiral"\nsegment_mm = 4.0\nslices = 4\n'
SHORT = ("--duration", "2")
SUMMARY_KEYS = ("eps_rms_m", "eps_rms_rel", "e_dist_mech_J_per_m", "e_dist_elec_J_per_m", "distance_m",
                "completed", "sim_time_s", "steps", "initial_sinkage_m", "wall_time_s", "compile_time_s", "status")
TIMING_KEYS = ("wall_time_s", "compile_time_s")
CHATTER = "failed: contact chatter"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def rover_file(tmp_path_factory):
    """The default rover with a coarse wheel, for speed, every key written (so no key is
    defaulted, and nothing is said on stderr)."""
    path = tmp_path_factory.mktemp("rover") / "coarse_rover.toml"
    wheel = tomllib.loads(COARSE_WHEEL)["wheel"]
    coarse = RoverSpec(wheel=SpiralWheel(**{k: v for k, v in wheel.items() if k != "type"}))
    path.write_text(coarse.to_toml(), encoding="utf-8")
    return path


def run(capsys, *argv):
    """(exit status, stdout, stderr) of one in-process CLI call."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def simulate_json(capsys, rover_file, *argv):
    """The summary a successful ``simulate --json`` prints, checking it is all that is printed."""
    code, out, err = run(capsys, "simulate", "--rover", rover_file, *argv, "--json")
    assert code == 0, err
    assert err == ""
    assert len(out.splitlines()) == 1
    summary = json.loads(out)
    assert isinstance(summary, dict)
    return summary


def without_timings(summary):
    return {k: v for k, v in summary.items() if k not in TIMING_KEYS}


def assert_same_numbers(a, b, rel=0.0):
    """Two summaries agree in every field except the timings (numbers to ``rel``)."""
    a, b = without_timings(a), without_timings(b)
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], float) or (isinstance(a[key], list) and a[key] and isinstance(a[key][0], float)):
            assert a[key] == pytest.approx(b[key], rel=rel, abs=1e-15), key
        else:
            assert a[key] == b[key], key


# --- --print-rover -----------------------------------------------------------------------------


def test_print_rover_round_trips(capsys, rover_file, tmp_path):
    code, out, err = run(capsys, "simulate", "--rover", rover_file, "--print-rover")
    assert code == 0 and err == ""
    printed = tmp_path / "printed.toml"
    printed.write_text(out, encoding="utf-8")
    assert load_rover(printed) == load_rover(rover_file)
    assert load_rover(printed).wheel.segment_mm == 4.0


def test_print_default_rover(capsys, tmp_path):
    code, out, err = run(capsys, "simulate", "--print-rover")
    assert code == 0 and err == ""
    printed = tmp_path / "default.toml"
    printed.write_text(out, encoding="utf-8")
    assert load_rover(printed) == RoverSpec()


def test_print_rover_says_where_missing_keys_come_from(capsys):
    code, out, err = run(capsys, "simulate", "--print-rover")
    assert code == 0
    assert out.splitlines()[0] == "# keys a rover file leaves out come from the default rover (sandsteer simulate --print-rover)"


@pytest.mark.parametrize("text, said", [
    ("chassis_length_m = 0.3\n", "name, mass_kg, chassis_width_m"),
    ("", "it is empty"),
    ('mass_kg = 3.0\n[motor]\nbase_load_W = 3.0\n', "motor.gear_ratio"),
], ids=["without mass_kg", "empty", "a partial [motor]"])
def test_a_rover_file_that_leaves_keys_out_says_which_once(capsys, tmp_path, text, said):
    """A rover TOML without mass_kg, or empty, silently took the defaults."""
    path = tmp_path / "partial.toml"
    path.write_text(text, encoding="utf-8")
    code, out, err = run(capsys, "simulate", "--rover", path, "--print-rover")
    assert code == 0
    assert err.startswith(f"sandsteer: warning: rover file {path}: ") and said in err
    assert err.rstrip().endswith("taken from the default rover (sandsteer simulate --print-rover shows it)")
    assert len(err.splitlines()) == 1
    code, out, err = run(capsys, "simulate", "--rover", path, "--print-rover")
    assert code == 0 and err == ""  # once per file


# --- --json ------------------------------------------------------------------------------------


def test_json_summary(capsys, rover_file):
    s = simulate_json(capsys, rover_file, *SHORT)
    for key in SUMMARY_KEYS:
        assert key in s, key
    assert s["status"] == "ok"
    assert s["eps_rms_rel"] == pytest.approx(s["eps_rms_m"] / 0.6, rel=1e-12)
    assert s["radius_m"] == 0.6
    # the default integration (SPEC §5 "Step size"): linearly implicit Euler at 5 ms, raw contact
    assert s["dt_s"] == DEFAULT_INTEGRATION.dt_s == 0.005
    assert s["integrator"] == "linearly-implicit" and s["jacobian_every"] == 8
    assert s["steps"] == round(s["sim_time_s"] / 0.005)
    assert s["sim_time_s"] == pytest.approx(2.0, abs=1e-9)
    assert s["completed"] is False  # 2 s at 6 RPM cannot sweep 90 deg
    assert s["wheel_rpm"] == [6.0, 6.0, 6.0, 6.0] and s["steer_deg"] == [0.0, 0.0]
    assert s["model"] == "drfm" and s["medium"] == "quartz_sand"
    assert s["contact_filter_s"] == 0
    assert 0 < s["initial_sinkage_m"] < 0.06
    assert s["distance_m"] > 0
    assert 0 < s["e_dist_mech_J_per_m"] < s["e_dist_elec_J_per_m"]
    assert s["wall_time_s"] >= 0 and s["compile_time_s"] >= 0
    for key in SUMMARY_KEYS[:-1]:
        assert isinstance(s[key], (int, float)), key


def test_json_is_deterministic(capsys, rover_file):
    a = simulate_json(capsys, rover_file, *SHORT)
    b = simulate_json(capsys, rover_file, *SHORT)
    assert_same_numbers(a, b)


def test_text_report(capsys, rover_file):
    code, out, err = run(capsys, "simulate", "--rover", rover_file, *SHORT)
    assert code == 0 and err == ""
    for word in ("status", "eps_RMS", "J/m", "steps"):
        assert word in out


def test_full_arc_stops_at_the_sector_or_at_t_max(capsys, rover_file):
    s = simulate_json(capsys, rover_file, "--group", "G3")
    assert s["status"] == "ok"
    # T_max: twice the arc time at the FL rim speed (6 RPM, 0.06 m), SPEC §7
    t_max = 2 * 0.6 * (math.pi / 2) / (6 * 2 * math.pi / 60 * 0.06)
    assert s["duration_s"] == pytest.approx(t_max, rel=1e-9)
    if s["completed"]:
        assert s["swept_angle_deg"] >= 90.0 - 1e-6
        assert s["sim_time_s"] < t_max
    else:
        assert s["sim_time_s"] == pytest.approx(t_max, abs=DEFAULT_INTEGRATION.dt_s)
    assert s["steps"] == round(s["sim_time_s"] / DEFAULT_INTEGRATION.dt_s)


# --- --out -------------------------------------------------------------------------------------


def test_out_writes_the_four_files(capsys, rover_file, tmp_path):
    out_dir = tmp_path / "run"
    code, out, err = run(capsys, "simulate", "--rover", rover_file, *SHORT, "--out", out_dir)
    assert code == 0 and err == ""
    assert str(out_dir) in out
    assert sorted(p.name for p in out_dir.iterdir()) == sorted(
        ["trajectory.parquet", "summary.json", "forces.png", "trajectory.png"])

    frame = pd.read_parquet(out_dir / "trajectory.parquet")
    for column in ("time_s", "x_m", "y_m", "elec_power_W"):
        assert column in frame.columns
    for w in ("fl", "fr", "rl", "rr"):
        for column in (f"{w}_force_x_N", f"{w}_force_z_N", f"{w}_drive_torque_Nm", f"{w}_current_A",
                       f"{w}_sinkage_m", f"{w}_slip_ratio", f"{w}_slip_angle_rad", f"{w}_omega_rad_s"):
            assert column in frame.columns, column
    assert np.isfinite(frame.to_numpy()).all()
    t = frame["time_s"].to_numpy()
    assert t[0] == 0.0
    np.testing.assert_allclose(np.diff(t)[:-1], 0.01, atol=1e-9)
    assert 0 < t[-1] - t[-2] <= 0.01 + 1e-9
    assert t[-1] == pytest.approx(2.0, abs=1e-9)
    assert (frame["elec_power_W"] > 0).all()
    assert frame[[f"{w}_force_z_N" for w in ("fl", "fr", "rl", "rr")]].to_numpy().sum(axis=1).mean() \
        == pytest.approx(3.0 * 9.81, rel=0.2)  # on average the sand carries the weight

    summary = json.loads((out_dir / "summary.json").read_text(encoding="utf-8"))
    printed = simulate_json(capsys, rover_file, *SHORT)
    assert_same_numbers(summary, printed)

    for name in ("forces.png", "trajectory.png"):
        data = (out_dir / name).read_bytes()
        assert data.startswith(PNG_SIGNATURE), name
        assert len(data) > 5000, name
    assert not [p for p in out_dir.iterdir() if p.name.startswith(".")]  # no temporaries left


def test_out_creates_missing_parents(capsys, rover_file, tmp_path):
    out_dir = tmp_path / "a" / "b"
    code, _, err = run(capsys, "simulate", "--rover", rover_file, "--duration", "0.5", "--out", out_dir, "--json")
    assert code == 0, err
    assert (out_dir / "summary.json").is_file()


def test_sample_hz_halves_the_rows(capsys, rover_file, tmp_path):
    rows = {}
    for hz in (100, 50):
        out_dir = tmp_path / f"hz{hz}"
        code, _, err = run(capsys, "simulate", "--rover", rover_file, *SHORT, "--sample-hz", hz, "--out", out_dir,
                           "--json")
        assert code == 0, err
        frame = pd.read_parquet(out_dir / "trajectory.parquet")
        rows[hz] = len(frame)
        t = frame["time_s"].to_numpy()
        np.testing.assert_allclose(np.diff(t)[:-1], 1.0 / hz, atol=1e-9)
    assert abs(rows[50] - rows[100] / 2) <= 1, rows


# --- flags that must mean the same run --------------------------------------------------------


def test_ratios_equal_rpm(capsys, rover_file):
    by_ratios = simulate_json(capsys, rover_file, *SHORT, "--ratios", "1.2", "0.8", "1.2", "--ref-rpm", "6")
    by_rpm = simulate_json(capsys, rover_file, *SHORT, "--rpm", "6", "7.2", "4.8", "7.2")
    # 6 * 1.2 and 6 * 0.8 are one ulp off 7.2 and 4.8: the same run to round-off
    assert_same_numbers(by_ratios, by_rpm, rel=1e-9)
    assert by_ratios["wheel_rpm"] == pytest.approx([6.0, 7.2, 4.8, 7.2], rel=1e-12)


def test_group_equals_explicit_command(capsys, rover_file):
    group = simulate_json(capsys, rover_file, *SHORT, "--group", "G3")
    explicit = simulate_json(capsys, rover_file, *SHORT, "--radius", "0.6", "--steer-deg", "7", "12",
                             "--rpm", "6", "7.2", "4.8", "7.2")
    assert_same_numbers(group, explicit)
    assert group["steer_deg"] == [7.0, 12.0] and group["radius_m"] == 0.6
    lower_case = simulate_json(capsys, rover_file, *SHORT, "--group", "g3")
    assert_same_numbers(group, lower_case)


def test_group_radius_can_be_overridden(capsys, rover_file):
    s = simulate_json(capsys, rover_file, "--duration", "0.5", "--group", "G3", "--radius", "0.9")
    assert s["radius_m"] == 0.9 and s["steer_deg"] == [7.0, 12.0]


def test_fixed_duration_mode(capsys, rover_file):
    s = simulate_json(capsys, rover_file, "--duration", "3", "--no-stop-at-sector")
    assert s["sim_time_s"] == pytest.approx(3.0, abs=1e-9)
    assert s["steps"] == 600  # 3 s at the default 5 ms
    assert s["duration_s"] == 3.0


def test_dt_changes_the_step_count(capsys, rover_file):
    s = simulate_json(capsys, rover_file, "--duration", "1", "--dt", "0.001")
    assert s["dt_s"] == 0.001 and s["steps"] == 1000
    assert s["sim_time_s"] == pytest.approx(1.0, abs=1e-9)


def test_raw_contact_runs(capsys, rover_file):
    s = simulate_json(capsys, rover_file, *SHORT, "--raw-contact")
    assert s["status"] == "ok" or s["status"].startswith(CHATTER), s["status"]
    assert s["contact_filter_s"] == 0


def test_the_default_integration_and_the_study_step_reach_the_run(capsys, rover_file):
    """SPEC §5 "Step size": the default is the larger-step integration, 2 s at 5 ms in 400 steps,
    401 wrench evaluations plus 6 for each of the 50 refreshes of the velocity sensitivity, and
    the same as the flags that spell it out; the coarse probe mesh is this coarse wheel's own
    (it is at the floor, rover.simulate.coarse_probe_wheel), so --jacobian-mesh run gives the
    same numbers; --study-step is the study's 2 ms semi-implicit step behind the 10 ms contact
    low-pass, one wrench evaluation per step."""
    s = simulate_json(capsys, rover_file, *SHORT, "--no-stop-at-sector")
    assert s["status"] == "ok"
    assert (s["integrator"], s["jacobian_every"], s["dt_s"], s["contact_filter_s"]) == ("linearly-implicit", 8, 0.005, 0)
    assert s["jacobian_mesh"] == "coarse-centroid" and s["jacobian_evaluations"] == 6 * 50
    assert s["steps"] == 400 and s["wrench_evaluations"] == 401 + 6 * 50
    assert s["jacobian_triangles_per_wheel"] == s["triangles_per_wheel"]
    spelt = simulate_json(capsys, rover_file, *SHORT, "--no-stop-at-sector", "--raw-contact", "--dt", "0.005",
                          "--integrator", "linearly-implicit", "--jacobian-every", "8", "--jacobian-mesh", "coarse-centroid")
    assert_same_numbers(s, spelt)
    own = simulate_json(capsys, rover_file, *SHORT, "--no-stop-at-sector", "--jacobian-mesh", "run")
    assert own.pop("jacobian_mesh") == "run"
    assert_same_numbers({k: v for k, v in s.items() if k != "jacobian_mesh"}, own)
    study = simulate_json(capsys, rover_file, *SHORT, "--no-stop-at-sector", "--study-step")
    assert (study["integrator"], study["dt_s"], study["contact_filter_s"]) == ("semi-implicit", 0.002, 0.01)
    assert study["steps"] == 1000 and study["wrench_evaluations"] == study["steps"] + 1
    # a flag given with --study-step replaces that one field
    raw = simulate_json(capsys, rover_file, *SHORT, "--no-stop-at-sector", "--study-step", "--raw-contact",
                        "--dt", "0.001")
    assert (raw["integrator"], raw["dt_s"], raw["contact_filter_s"]) == ("semi-implicit", 0.001, 0)


def test_no_rest_hold_lets_a_parked_rover_creep(capsys, rover_file):
    parked = ["--rpm", "0", "0", "0", "0", "--duration", "1", "--no-stop-at-sector"]
    held = simulate_json(capsys, rover_file, *parked)
    free = simulate_json(capsys, rover_file, *parked, "--no-rest-hold")
    assert held["rest_hold_m_s"] == 1e-3 and free["rest_hold_m_s"] == 0
    assert held["status"] == "ok" and held["distance_m"] == 0.0
    assert free["distance_m"] > 1e-4


def test_rft3d_differs_from_drfm(capsys, rover_file):
    drfm = simulate_json(capsys, rover_file, *SHORT)
    rft3d = simulate_json(capsys, rover_file, *SHORT, "--model", "rft3d")
    assert rft3d["model"] == "rft3d"
    assert rft3d["status"] == "ok"
    assert rft3d["initial_sinkage_m"] != drfm["initial_sinkage_m"]
    assert rft3d["e_dist_elec_J_per_m"] != drfm["e_dist_elec_J_per_m"]
    assert rft3d["distance_m"] != drfm["distance_m"]


def test_leading_ramp_and_quadrature_flags(capsys, rover_file):
    """--leading-ramp-deg overrides the medium's theta_0 (recorded in the summary and in its
    medium TOML), --quadrature picks the rule (clipped by default); the evaluated-triangle
    count is in the summary."""
    base = simulate_json(capsys, rover_file, *SHORT, "--leading-ramp-deg", "0", "--quadrature", "centroid")
    ramp = simulate_json(capsys, rover_file, *SHORT, "--leading-ramp-deg", "4", "--quadrature", "centroid")
    clipped = simulate_json(capsys, rover_file, *SHORT, "--leading-ramp-deg", "0")
    assert (base["leading_ramp_deg"], ramp["leading_ramp_deg"]) == (0.0, 4.0)
    assert "leading_ramp_deg = 4.0" in ramp["medium_toml"]
    assert (base["quadrature"], clipped["quadrature"]) == ("centroid", "clipped")
    assert ramp["e_dist_elec_J_per_m"] != base["e_dist_elec_J_per_m"]
    assert clipped["e_dist_elec_J_per_m"] != base["e_dist_elec_J_per_m"]
    n = base["evaluated_triangles_per_wheel_step"]
    assert 0 < clipped["evaluated_triangles_per_wheel_step"] < n < base["triangles_per_wheel"]


def test_allow_out_of_range(capsys, rover_file):
    s = simulate_json(capsys, rover_file, *SHORT, "--steer-deg", "20", "0", "--allow-out-of-range")
    assert s["steer_deg"] == [20.0, 0.0]
    assert s["status"] == "ok"


# --- bad input ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bad_rover(tmp_path_factory):
    path = tmp_path_factory.mktemp("bad") / "broken_rover.toml"
    path.write_text("mass_kg = [3.0\n", encoding="utf-8")
    return path


BAD_INPUT = {
    "steering above 15 deg": (["--steer-deg", "20", "0"], "steering"),
    "negative steering": (["--steer-deg", "5", "-1"], "steering"),
    "NaN steering": (["--steer-deg", "nan", "0"], "--steer-deg"),
    "negative ratio": (["--ratios", "1.2", "-0.1", "1.2"], "--ratios"),
    "zero dt": (["--dt", "0"], "--dt"),
    "negative dt": (["--dt", "-1"], "--dt"),
    "dt too large": (["--dt", "0.05"], "--dt"),
    "zero duration": (["--duration", "0"], "--duration"),
    "sample rate above 1/dt": (["--sample-hz", "1000"], "--sample-hz"),
    "unknown group": (["--group", "G9"], "G9"),
    "group with rpm": (["--group", "G3", "--rpm", "6", "6", "6", "6"], "--group"),
    "group with steering": (["--group", "G3", "--steer-deg", "5", "5"], "--group"),
    "rpm and ratios": (["--rpm", "6", "6", "6", "6", "--ratios", "1", "1", "1"], "--ratios"),
    "malformed rover file": (["--rover", "{bad_rover}"], "broken_rover.toml"),
    "missing rover file": (["--rover", "{tmp}/no_rover.toml"], "no_rover.toml"),
    "unknown medium": (["--medium", "quicksand"], "unknown medium"),
    "unknown model": (["--model", "rft2d"], "unknown force model"),
    "ramp of 90 deg": (["--leading-ramp-deg", "90"], "leading_ramp_deg"),
    "negative ramp": (["--leading-ramp-deg", "-1"], "--leading-ramp-deg"),
    "unknown quadrature": (["--quadrature", "simpson"], "--quadrature"),
    "unknown flag": (["--bogus"], "--bogus"),
    # plausible ranges (README): wheel speeds within 600 RPM, steering within 90 deg, R in 0.05-20 m
    "wheel speed beyond 600 RPM": (["--rpm", "6e9", "6", "6", "6"], "wheel speed FL 6e+09 RPM"),
    "ratio times ref-rpm beyond 600 RPM": (["--ratios", "1e9", "1", "1"], "wheel speed FR"),
    "steering beyond 90 deg even when allowed": (["--steer-deg", "700", "0", "--allow-out-of-range"],
                                                 "steering FL 700 deg"),
    "radius far too large": (["--radius", "1e300"], "radius"),
    "duration beyond an hour": (["--duration", "1e12"], "--duration 1e+12 s: outside (0, 3600] s"),
    "radius far too small": (["--radius", "0.001"], "0.05-20 m"),
    "unknown integrator": (["--integrator", "rk4"], "--integrator"),
    "zero jacobian refresh": (["--integrator", "linearly-implicit", "--jacobian-every", "0"], "--jacobian-every"),
}


@pytest.mark.parametrize("argv, fragment", BAD_INPUT.values(), ids=BAD_INPUT.keys())
def test_bad_input_is_one_line_exit_2_and_writes_nothing(capsys, rover_file, bad_rover, tmp_path, argv, fragment):
    argv = [a.format(bad_rover=bad_rover, tmp=tmp_path) for a in argv]
    out_dir = tmp_path / "out"
    rover = [] if "--rover" in argv else ["--rover", rover_file]
    code, out, err = run(capsys, "simulate", *rover, *SHORT, *argv, "--out", out_dir, "--json")
    assert_one_line_error(code, out, err)
    assert fragment in err
    assert not out_dir.exists()


def test_a_default_duration_beyond_an_hour_asks_for_duration(capsys, rover_file, tmp_path):
    code, out, err = run(capsys, "simulate", "--rover", rover_file, "--rpm", "0.01", "6", "6", "6",
                         "--out", tmp_path / "o")
    assert_one_line_error(code, out, err)
    assert "above 3600 s: give --duration" in err and not (tmp_path / "o").exists()


def test_out_is_an_existing_file(capsys, rover_file, tmp_path):
    target = tmp_path / "taken"
    target.write_text("keep me\n", encoding="utf-8")
    code, out, err = run(capsys, "simulate", "--rover", rover_file, *SHORT, "--out", target)
    assert_one_line_error(code, out, err)
    assert "--out" in err
    assert target.read_text(encoding="utf-8") == "keep me\n"
    assert list(tmp_path.iterdir()) == [target]


@pytest.mark.parametrize("folder", ["other", "/"], ids=["a folder of other files", "the filesystem root"])
def test_out_that_holds_other_files_is_refused_and_left_alone(capsys, rover_file, tmp_path, folder):
    """--out wrote into any existing folder, the root included, overwriting its files."""
    target = tmp_path / folder if folder == "other" else folder
    if folder == "other":
        target.mkdir()
        (target / "summary.json").write_text('{"mine": true}\n', encoding="utf-8")
        (target / "notes.txt").write_text("keep me\n", encoding="utf-8")
    code, out, err = run(capsys, "simulate", "--rover", rover_file, *SHORT, "--out", target)
    assert_one_line_error(code, out, err)
    assert "holds files that are not a simulate output" in err
    if folder == "other":
        assert sorted(p.name for p in target.iterdir()) == ["notes.txt", "summary.json"]
        assert (target / "summary.json").read_text(encoding="utf-8") == '{"mine": true}\n'


def test_out_that_holds_an_earlier_run_or_nothing_is_written(capsys, rover_file, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    for _ in range(2):  # an empty folder, then the same folder holding that run
        code, _, err = run(capsys, "simulate", "--rover", rover_file, "--duration", "0.2", "--out", empty, "--json")
        assert code == 0, err
        assert (empty / "summary.json").is_file()


def test_wheel_flag_with_a_mesh_file_equals_the_built_in_wheel(tmp_path, capsys):
    from sandsteer.geometry.io import export_stl
    from sandsteer.geometry.wheels import SmoothWheel

    stl = tmp_path / "smooth.stl"
    export_stl(SmoothWheel().mesh(), stl)
    # the built-in wheel's Jacobian probes may take a coarser mesh of it, a file's take its own
    common = ["simulate", "--group", "G3", "--duration", "1", "--json", "--jacobian-mesh", "run"]
    assert main(common + ["--wheel", "smooth"]) == 0
    built_in = json.loads(capsys.readouterr().out)
    assert main(common + ["--wheel", str(stl)]) == 0
    from_file = json.loads(capsys.readouterr().out)
    # binary STL stores float32 coordinates: the same wheel to about 1e-7
    for key in ("eps_rms_m", "distance_m", "e_dist_elec_J_per_m", "initial_sinkage_m"):
        assert from_file[key] == pytest.approx(built_in[key], rel=1e-4), key


def test_summary_records_the_rover_medium_model_and_code_version(capsys, rover_file, tmp_path):
    import tomllib

    from sandsteer import __version__
    from sandsteer.rover.spec import rover_from_dict
    from sandsteer.terrain.media import load_medium, medium_from_dict

    out_dir = tmp_path / "run"
    code, out, err = run(capsys, "simulate", "--rover", rover_file, "--model", "rft3d", "--duration", "0.5",
                         "--out", out_dir, "--json")
    assert code == 0, err
    summary = json.loads((out_dir / "summary.json").read_text(encoding="utf-8"))
    assert summary == {**json.loads(out), **{k: summary[k] for k in TIMING_KEYS}}  # --json prints the same record
    assert (summary["model"], summary["code_version"]) == ("rft3d", __version__)
    assert rover_from_dict(tomllib.loads(summary["rover_toml"]), where="summary") == load_rover(rover_file)
    assert medium_from_dict(tomllib.loads(summary["medium_toml"]), where="summary") == load_medium("quartz_sand")


def _full_disk(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.mark.parametrize("existing", [False, True], ids=["new folder", "folder of an earlier run"])
def test_a_full_disk_is_one_line_exit_1_and_leaves_no_half_written_run(capsys, rover_file, tmp_path, monkeypatch,
                                                                         existing):
    """The disk fills up when the figures are written, after trajectory.parquet and
    summary.json: one line naming the file and the free space, status 1, and the folder as it
    was before (none, or the earlier run's four files), with no temporary file left."""
    import matplotlib.figure

    out = tmp_path / "run"
    if existing:
        assert run(capsys, "simulate", "--rover", rover_file, *SHORT, "--out", out)[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()} if existing else None
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", _full_disk)
    code, stdout, err = run(capsys, "simulate", "--rover", rover_file, "--duration", "1", "--out", out)
    assert code == 1 and stdout == "" and len(err.splitlines()) == 1, err
    assert err.startswith(f"sandsteer: error: no space left on the device to write {out / 'forces.png'}"), err
    assert " free there" in err and "Traceback" not in err
    if existing:
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    else:
        assert not out.exists()
    assert not list(tmp_path.rglob("*.tmp"))


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_terminal_sees_progress_and_the_whole_command_time(capsys, rover_file, monkeypatch):
    """On a terminal, a long run shows a progress line on stderr, made while the compiled loop
    runs (it releases the GIL), and the speed line gives the whole command's time beside the
    loop's; the run's numbers are those of a run without progress."""
    from sandsteer.cli import simulate as simulate_cli
    from sandsteer.rover import simulate

    reference = simulate_json(capsys, rover_file, *SHORT)
    monkeypatch.setattr(simulate_cli, "PROGRESS_AFTER_S", 0.0)  # "long" from the start
    monkeypatch.setattr(simulate, "PROGRESS_EVERY_S", 0.005)
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    code, out, _ = run(capsys, "simulate", "--rover", rover_file, *SHORT, "--json")
    err = terminal.getvalue()
    assert code == 0, err
    assert without_timings(json.loads(out)) == without_timings(reference)
    lines = err.split("\r")
    assert lines[0] == "" and err.endswith("\n") and err.count("\n") == 1, err
    shown = [float(re.match(r"simulate: +([0-9.]+) of 2 s simulated", line).group(1)) for line in lines[1:]]
    assert len(shown) >= 3 and shown == sorted(shown), err
    assert 0.0 < shown[1] < 2.0 and shown[-1] == pytest.approx(reference["sim_time_s"], abs=0.05)
    code, out, _ = run(capsys, "simulate", "--rover", rover_file, *SHORT)
    speed = next(line for line in out.splitlines() if line.startswith("speed"))
    wall, whole = map(float, re.match(r"speed +([0-9.]+) s wall .*, whole command ([0-9.]+) s$", speed).groups())
    assert whole >= wall
