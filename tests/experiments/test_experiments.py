"""Trial logs scored like simulations, grouped, and used to calibrate the model (SPEC §8).

The trials are synthetic: the default rover with a coarse spiral wheel, simulated for 4 s on
sand 1.3 times as stiff as the default and with a base load of 2.8 W and a no-load current of
0.08 A (defaults 3.5 W, 0.06 A), then sampled as the study's loggers would (pose 100 Hz with
0.1 mm noise, current 1 kHz with 0.01 A noise). Everything downstream sees only the CSV files.
"""

import json
import math

import numpy as np
import pandas as pd
import pytest

from sandsteer.cli import main
from sandsteer.experiments import calibrate as cal
from sandsteer.experiments.evaluate import PATH_SPACING_M, evaluate_trial
from sandsteer.experiments.trials import load_trials
from sandsteer.rover.motor import MotorSpec, total_supply_current
from sandsteer.rover.simulate import GROUPS, RPM, prepare_wheels, static_equilibrium
from sandsteer.rover.spec import load_rover
from sandsteer.terrain.media import PRESETS, load_medium
from tests.experiments.synthetic import (
    COARSE_ROVER_TOML,
    coarse_rover,
    pose_and_current,
    simulate_trial,
    write_csv,
)
from tests.unit.cli_checks import assert_one_line_error

TRUE_SCALE = 1.3e6
TRUE_MOTOR = {"base_load_W": 2.8, "no_load_current_A": 0.08}
DURATION_S = 4.0
CONTRACT = ("eps_rms_m", "eps_rms_rel", "distance_m", "energy_J", "e_dist_J_per_m", "duration_s")


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def truth(tmp_path_factory):
    """Two configurations (G3 front steering, G4 differential, R = 0.6 m) simulated on the
    'true' sand and motors; logs, a trials file and the coarse default rover written out."""
    folder = tmp_path_factory.mktemp("trials")
    rover = coarse_rover(TRUE_MOTOR)
    medium = PRESETS["quartz_sand"].with_scale("drfm", TRUE_SCALE)
    wheels = prepare_wheels(rover)
    rng = np.random.default_rng(2026)
    runs, tables = {}, []
    for group in ("G3", "G4"):
        radius, steer, rpm = GROUPS[group]
        result = simulate_trial(rover, medium, steer, rpm, radius, DURATION_S, wheels)
        assert result.summary["status"] == "ok"
        eq = static_equilibrium(rover, wheels, medium, "drfm", tuple(math.radians(a) for a in steer))
        pose, current = pose_and_current(result, rng, t0_s=100.0)
        write_csv(folder / f"{group}_pose.csv", pose)
        write_csv(folder / f"{group}_current.csv", current)
        runs[group] = (result, pose, current)
        tables.append(f'[[trial]]\ngroup = "{group}"\nradius_m = {radius}\nsteer_deg = {list(steer)}\n'
                      f'rpm = {list(rpm)}\npose = "{group}_pose.csv"\ncurrent = "{group}_current.csv"\n'
                      f'static_sinkage_mm = {[1e3 * s for s in eq.sinkage_m]}\n')
    (folder / "trials.toml").write_text("voltage_V = 12.0\n\n" + "\n".join(tables), encoding="utf-8")
    (folder / "rover.toml").write_text(COARSE_ROVER_TOML, encoding="utf-8")
    return {"folder": folder, "runs": runs}


def evaluate_json(capsys, pose, current, *extra, radius=0.6):
    code, out, err = run(capsys, "evaluate", "--trajectory", pose, "--current", current, "--radius", radius,
                         *extra, "--json")
    assert code == 0, err
    assert len(out.splitlines()) == 1
    return json.loads(out)


# --- metrics -------------------------------------------------------------------------------


def test_synthetic_logs_give_back_the_simulation_metrics(capsys, truth):
    folder = truth["folder"]
    for group in ("G3", "G4"):
        result = truth["runs"][group][0]
        s = result.summary
        got = evaluate_json(capsys, folder / f"{group}_pose.csv", folder / f"{group}_current.csv")
        assert set(CONTRACT) <= set(got)
        # 0.1 mm capture noise adds about sigma^2 / (2 eps) = 2 um to eps_RMS; the 100 Hz poses are
        # a fifth of the 500 Hz samples the simulation scored
        assert got["eps_rms_m"] == pytest.approx(s["eps_rms_m"], abs=2e-5)
        assert got["eps_rms_rel"] == pytest.approx(got["eps_rms_m"] / 0.6, rel=1e-12)
        # D on the path resampled at 5 mm against the raw simulated length: within 0.5 %
        assert got["distance_m"] == pytest.approx(s["distance_m"], rel=5e-3)
        # 12 V x the 1 kHz current (0.01 A noise averages out over 4,000 samples) against the
        # kernel's integral of the supply power
        assert got["energy_J"] == pytest.approx(s["energy_elec_J"], rel=2e-3)
        assert got["e_dist_J_per_m"] == pytest.approx(s["e_dist_elec_J_per_m"], rel=5e-3)
        assert got["duration_s"] == pytest.approx(DURATION_S, abs=1e-9)
        assert got["path_spacing_m"] == PATH_SPACING_M
        assert got["e_dist_J_per_m"] == pytest.approx(got["energy_J"] / got["distance_m"], rel=1e-12)


def test_simulate_beside_a_single_trial_reproduces_its_own_source(capsys, truth, tmp_path):
    """--simulate with the true sand and motors simulates exactly the run that made the logs."""
    folder = truth["folder"]
    (tmp_path / "true_sand.toml").write_text(f"zeta_N_per_m3 = {TRUE_SCALE!r}\n", encoding="utf-8")
    motor = "".join(f"{k} = {v!r}\n" for k, v in TRUE_MOTOR.items())
    (tmp_path / "true_rover.toml").write_text(COARSE_ROVER_TOML + "\n[motor]\n" + motor, encoding="utf-8")
    got = evaluate_json(capsys, folder / "G3_pose.csv", folder / "G3_current.csv", "--group", "G3", "--simulate",
                        "--medium", tmp_path / "true_sand.toml", "--rover", tmp_path / "true_rover.toml")
    source = truth["runs"]["G3"][0].summary
    assert got["strategy"] == "fs" and got["group"] == "G3"
    assert got["sim_e_dist_J_per_m"] == pytest.approx(source["e_dist_elec_J_per_m"], rel=1e-3)
    assert got["sim_eps_rms_m"] == pytest.approx(source["eps_rms_m"], rel=1e-2)
    assert got["sim_e_dist_J_per_m"] == pytest.approx(got["e_dist_J_per_m"], rel=5e-3)
    # and on the default sand and motors the model disagrees with these logs by more than that
    default = evaluate_json(capsys, folder / "G3_pose.csv", folder / "G3_current.csv", "--group", "G3",
                            "--simulate", "--rover", folder / "rover.toml")
    assert abs(default["sim_e_dist_J_per_m"] / got["e_dist_J_per_m"] - 1) > 0.03


def test_mm_and_ms_give_the_same_metrics(capsys, truth, tmp_path):
    _, pose, current = truth["runs"]["G3"]
    write_csv(tmp_path / "p.csv", pose)
    write_csv(tmp_path / "c.csv", current)
    si = evaluate_json(capsys, tmp_path / "p.csv", tmp_path / "c.csv")
    milli = {"t": 1e3, "x": 1e3, "y": 1e3}
    # units in the header
    write_csv(tmp_path / "p_mm.csv", pose, header=["t [ms]", "x [mm]", "y [mm]", "yaw"], scale=milli, fmt="%.12g")
    write_csv(tmp_path / "c_ms.csv", current, header=["t_ms", "current"], scale={"t": 1e3}, fmt="%.12g")
    header = evaluate_json(capsys, tmp_path / "p_mm.csv", tmp_path / "c_ms.csv")
    # units by flag, plain header
    write_csv(tmp_path / "p_plain.csv", pose, scale=milli, fmt="%.12g")
    write_csv(tmp_path / "c_plain.csv", current, scale={"t": 1e3}, fmt="%.12g")
    flags = evaluate_json(capsys, tmp_path / "p_plain.csv", tmp_path / "c_plain.csv", "--time-units", "ms",
                          "--length-units", "mm")
    for got in (header, flags):
        for key in CONTRACT:
            assert got[key] == pytest.approx(si[key], rel=1e-7), key
    # and a wrong flag changes them: the units really are applied
    wrong = evaluate_json(capsys, tmp_path / "p_plain.csv", tmp_path / "c_plain.csv", "--time-units", "ms")
    # (millimetres read as metres: a path a thousand times longer, its noise too)
    assert wrong["distance_m"] > 900 * si["distance_m"]


def test_eps_rms_weighs_time_not_rows(capsys, truth, tmp_path):
    """A log captured at 1 kHz for its first second and 100 Hz after scores the eps_RMS of the
    uniform 100 Hz log (SPEC §7 samples at 100 Hz); an average over rows would not."""
    _, pose, current = truth["runs"]["G3"]
    write_csv(tmp_path / "c.csv", current)
    t = pose["t"] - pose["t"][0]
    dense_t = np.concatenate((np.arange(0.0, 1.0, 0.001), t[t >= 1.0]))
    dense = {"t": dense_t + pose["t"][0], **{k: np.interp(dense_t, t, pose[k]) for k in ("x", "y")}}
    write_csv(tmp_path / "uniform.csv", {k: pose[k] for k in ("t", "x", "y")})
    write_csv(tmp_path / "dense.csv", dense)
    uniform = evaluate_json(capsys, tmp_path / "uniform.csv", tmp_path / "c.csv")
    mixed = evaluate_json(capsys, tmp_path / "dense.csv", tmp_path / "c.csv")
    assert mixed["eps_rms_m"] == pytest.approx(uniform["eps_rms_m"], rel=1e-6)
    assert mixed["distance_m"] == pytest.approx(uniform["distance_m"], rel=1e-3)
    from sandsteer.task import ArcTask, rms_error_m

    by_rows = rms_error_m(ArcTask(0.6), np.column_stack((dense["x"], dense["y"])))
    assert abs(by_rows / uniform["eps_rms_m"] - 1) > 0.05  # the first second would count ten times


def test_own_frame_by_default_and_align_start_undoes_a_capture_frame(capsys, truth, tmp_path):
    result = truth["runs"]["G3"][0]
    rng = np.random.default_rng(7)
    pose, current = pose_and_current(result, rng, rotation_rad=2.0, offset_m=(1.5, -0.7))
    write_csv(tmp_path / "c.csv", current)
    write_csv(tmp_path / "p_yaw.csv", pose)
    write_csv(tmp_path / "p_noyaw.csv", {k: pose[k] for k in ("t", "x", "y")})
    reference = evaluate_json(capsys, truth["folder"] / "G3_pose.csv", truth["folder"] / "G3_current.csv")
    as_recorded = evaluate_json(capsys, tmp_path / "p_yaw.csv", tmp_path / "c.csv")
    assert as_recorded["eps_rms_m"] > 100 * reference["eps_rms_m"]  # 1.6 m away from the arc
    assert as_recorded["distance_m"] == pytest.approx(reference["distance_m"], rel=5e-3)  # D is frame-free
    with_yaw = evaluate_json(capsys, tmp_path / "p_yaw.csv", tmp_path / "c.csv", "--align-start")
    assert with_yaw["aligned"] is True
    # the yaw column fixes the heading exactly; the first pose carries 0.1 mm of noise
    assert with_yaw["eps_rms_m"] == pytest.approx(reference["eps_rms_m"], abs=2e-4)
    without_yaw = evaluate_json(capsys, tmp_path / "p_noyaw.csv", tmp_path / "c.csv", "--align-start")
    # from the first 3 cm of path: the rover's initial slip angle and the noise leave about a degree,
    # about 2 mm at the end of a 13 cm path
    assert without_yaw["eps_rms_m"] == pytest.approx(reference["eps_rms_m"], abs=1.5e-3)
    assert with_yaw["energy_J"] == pytest.approx(reference["energy_J"], rel=2e-3)


# --- trials file, groups, figures ----------------------------------------------------------


def test_trials_file_groups_repeats_and_writes_the_folder(capsys, truth, tmp_path):
    folder = truth["folder"]
    rng = np.random.default_rng(11)
    tables = []
    for group in ("G3", "G4"):
        radius, steer, rpm = GROUPS[group]
        for k in range(2):  # a second, noisier repeat of each
            pose, current = pose_and_current(truth["runs"][group][0], rng, pose_noise_m=2e-4 * (k + 1),
                                             current_noise_a=0.02 * (k + 1))
            write_csv(tmp_path / f"{group}_{k}_p.csv", pose, header=["t", "x", "y", "yaw"])
            write_csv(tmp_path / f"{group}_{k}_c.csv", current)
            tables.append(f'[[trial]]\ngroup = "{group}"\nradius_m = {radius}\nsteer_deg = {list(steer)}\n'
                          f'rpm = {list(rpm)}\npose = "{group}_{k}_p.csv"\ncurrent = "{group}_{k}_c.csv"\n')
    (tmp_path / "trials.toml").write_text("\n".join(tables), encoding="utf-8")
    out = tmp_path / "eval"
    code, _, err = run(capsys, "evaluate", "--trials", tmp_path / "trials.toml", "--out", out, "--simulate",
                            "--rover", folder / "rover.toml", "--medium", "quartz_sand")
    assert code == 0, err
    trials = pd.read_csv(out / "trials.csv")
    groups = pd.read_csv(out / "groups.csv").set_index("group")
    assert list(trials["group"]) == ["G3", "G3", "G4", "G4"]
    assert list(trials["strategy"]) == ["fs", "fs", "ds", "ds"]
    for group in ("G3", "G4"):
        members = trials[trials["group"] == group]
        for key in ("eps_rms_m", "e_dist_J_per_m", "distance_m"):
            assert groups.loc[group, f"{key}_mean"] == pytest.approx(np.mean(members[key]), rel=1e-12)
            assert groups.loc[group, f"{key}_std"] == pytest.approx(np.std(members[key], ddof=1), rel=1e-9)
        assert groups.loc[group, "n"] == 2
    savings = pd.read_csv(out / "savings.csv")
    fs, ds = groups.loc["G3", "e_dist_J_per_m_mean"], groups.loc["G4", "e_dist_J_per_m_mean"]
    assert savings.loc[0, "saving_rel"] == pytest.approx((ds - fs) / ds, rel=1e-12)
    # G3 (front steering) spends less per metre than G4 here, as the simulations that made the logs
    true = [truth["runs"][g][0].summary["e_dist_elec_J_per_m"] for g in ("G3", "G4")]
    assert savings.loc[0, "saving_rel"] == pytest.approx((true[1] - true[0]) / true[1], abs=0.01)
    se = [groups.loc[g, "e_dist_J_per_m_std"] / math.sqrt(2) for g in ("G3", "G4")]
    assert savings.loc[0, "saving_rel_std"] == pytest.approx(fs / ds * math.hypot(se[0] / fs, se[1] / ds), rel=1e-9)
    # error over time: the band is the mean and std of the two trials' errors at each time
    errors = pd.read_parquet(out / "errors.parquet")
    assert set(errors["source"]) == {"measured", "simulated"}
    bands = pd.read_parquet(out / "bands.parquet")
    g3 = bands[bands["group"] == "G3"].set_index("time_s")
    e = [errors[errors["trial"] == n].set_index("time_s")["error_m"] for n in ("G3_1", "G3_2")]
    t = 2.0
    near = g3.index[np.argmin(np.abs(g3.index - t))]
    pair = [float(np.interp(near, s.index, s.to_numpy())) for s in e]
    assert g3.loc[near, "mean_m"] == pytest.approx(np.mean(pair), rel=1e-9)
    assert g3.loc[near, "std_m"] == pytest.approx(np.std(pair, ddof=1), rel=1e-9)
    # the simulated configuration stands beside the measured one: the same rover on default sand
    assert groups.loc["G3", "sim_status"] == "ok"
    assert np.isfinite(groups.loc["G3", "sim_e_dist_J_per_m"])
    paths = pd.read_parquet(out / "paths.parquet")
    assert set(paths["source"]) == {"measured", "simulated"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["path_spacing_m"] == PATH_SPACING_M and len(summary["trials"]) == 4
    for name in ("paths.png", "errors.png"):
        assert (out / name).read_bytes().startswith(b"\x89PNG")
    assert "| G3 | FS | 0.6 | 2 |" in (out / "groups.md").read_text()


# --- calibration ---------------------------------------------------------------------------


def test_calibration_recovers_scale_and_motor_and_the_files_drive_simulate(capsys, truth, tmp_path):
    folder = truth["folder"]
    out = tmp_path / "calib"
    code, stdout, err = run(capsys, "calibrate", "--trials", folder / "trials.toml", "--fit", "scale,motor",
                            "--rover", folder / "rover.toml", "--out", out, "--json")
    assert code == 0, err
    record = json.loads(stdout)
    assert record == json.loads((out / "fit.json").read_text())
    scale_fit, motor_fit = record["fits"]
    scale = scale_fit["parameters"]["scale_N_per_m3"]["value"]
    assert scale == pytest.approx(TRUE_SCALE, rel=0.05)
    assert scale == pytest.approx(TRUE_SCALE, rel=0.01)  # in fact: static sinkages pin it
    assert scale_fit["rms_after"] < 0.01 * scale_fit["rms_before"]
    params = motor_fit["parameters"]
    for name, true in TRUE_MOTOR.items():
        assert params[name]["value"] == pytest.approx(true, rel=0.05), name
        assert params[name]["sigma"] < 0.05 * true
    assert motor_fit["rms_after"] < 0.2 * motor_fit["rms_before"]
    # the files are what simulate reads
    medium, rover = load_medium(str(out / "medium.toml")), load_rover(out / "rover.toml")
    assert medium.scale("drfm") == scale
    assert rover.motor.base_load_W == params["base_load_W"]["value"]
    assert rover.wheel.segment_mm == 4.0  # the rover calibrated is the rover given
    code, stdout, err = run(capsys, "simulate", "--group", "G3", "--medium", out / "medium.toml", "--rover",
                            out / "rover.toml", "--duration", "1", "--json")
    assert code == 0, err
    assert json.loads(stdout)["medium"] == "quartz_sand_calibrated"
    # and what optimize resolves its --rover and --medium into
    from sandsteer.sweep.options import sweep_config

    config = sweep_config({"radius": 0.6, "samples": 4, "rover": str(out / "rover.toml"),
                           "medium": str(out / "medium.toml")})
    assert config.medium.scale("drfm") == scale
    assert config.rover.motor.no_load_current_A == params["no_load_current_A"]["value"]
    assert "calibrated" in json.dumps(config.identity(), default=str)


def test_scale_from_paths_alone_and_a_gearbox_fit(truth):
    trials = load_trials(truth["folder"] / "trials.toml")
    evaluated = [evaluate_trial(t) for t in trials]
    rover = coarse_rover()
    fit, medium = cal.fit_scale(rover, PRESETS["quartz_sand"], "drfm", path_trials=evaluated)
    # softer sand sinks deeper and slips more: 30 % of scale moves the rover about 3 mm in 4 s
    assert fit.value[0] == pytest.approx(TRUE_SCALE, rel=0.05)
    assert fit.rms_after < 0.5 * fit.rms_before
    data, _ = cal.current_data(evaluated, rover, medium, "drfm")
    fields = ("base_load_W", "no_load_current_A", "gearbox_efficiency")
    fit, motor = cal.fit_motor(rover.motor, data, fields)
    assert motor.gearbox_efficiency == pytest.approx(MotorSpec().gearbox_efficiency, rel=0.05)
    assert motor.base_load_W == pytest.approx(2.8, rel=0.05)


def test_wheels_in_the_air_separate_base_load_from_no_load_current(tmp_path):
    """No torque: I = (P_base + sum_i (k_t G omega_i I_0 + R_w I_0^2) / eta_d) / V; two speeds tell
    the constant from the speed-proportional part (SPEC §8)."""
    true = MotorSpec(base_load_W=2.8, no_load_current_A=0.08)
    tables = []
    for k, rpm in enumerate((3.0, 9.0)):
        speeds = np.full(4, rpm * RPM)
        t = np.arange(0.0, 3.0, 0.001)
        current = float(total_supply_current(true, np.zeros(4), speeds)) + np.random.default_rng(k).normal(0, 0.01, len(t))
        write_csv(tmp_path / f"air{k}.csv", {"t": t, "current": current})
        tables.append(f'[[trial]]\ngroup = "air"\nair = true\nrpm = [{rpm}, {rpm}, {rpm}, {rpm}]\n'
                      f'current = "air{k}.csv"\n')
    (tmp_path / "trials.toml").write_text("\n".join(tables), encoding="utf-8")
    trials = load_trials(tmp_path / "trials.toml")
    from sandsteer.experiments.logs import read_current_log

    air = [(trial, read_current_log(trial.current_path)) for trial in trials]
    data, simulations = cal.current_data([], None, None, "drfm", air=air)
    assert simulations == 0
    fit, motor = cal.fit_motor(MotorSpec(), data)
    assert motor.base_load_W == pytest.approx(2.8, rel=0.01)
    assert motor.no_load_current_A == pytest.approx(0.08, rel=0.01)
    assert abs(fit.correlation[0][1]) < 0.99  # well separated, unlike two drives at similar speeds
    # gearbox efficiency does nothing without torque: refused, not reported as fitted
    with pytest.raises(Exception, match="do not change the modelled current"):
        cal.fit_motor(MotorSpec(), data, ("base_load_W", "gearbox_efficiency"))


@pytest.mark.parametrize("fit", ["scale,torque_constant,no_load_current,winding_resistance",
                                 "gearbox_efficiency,driver_efficiency,base_load,no_load_current,winding_resistance",
                                 "scale,friction", ""])
def test_unidentifiable_or_unknown_fit_names_are_refused(capsys, truth, tmp_path, fit):
    out = tmp_path / "never"
    code, stdout, err = run(capsys, "calibrate", "--trials", truth["folder"] / "trials.toml", "--fit", fit,
                            "--out", out)
    assert_one_line_error(code, stdout, err)
    assert "--fit" in err
    assert not out.exists()


def test_structure_matches_the_motor_model():
    """The invariance check rests on: (k_t, I_0, R_w) -> (s k_t, I_0 / s, s^2 R_w) leaves the
    current unchanged, while each parameter alone changes it."""
    rng = np.random.default_rng(3)
    torque = rng.uniform(0.02, 0.3, (50, 4))
    speed = np.array([6.0, 7.2, 4.8, 7.2]) * RPM
    base = MotorSpec()
    s = 1.7
    scaled = MotorSpec(torque_constant_Nm_per_A=s * base.torque_constant_Nm_per_A,
                       no_load_current_A=base.no_load_current_A / s,
                       winding_resistance_ohm=s * s * base.winding_resistance_ohm)
    i0 = total_supply_current(base, torque, speed)
    np.testing.assert_allclose(total_supply_current(scaled, torque, speed), i0, rtol=1e-12)
    one = MotorSpec(torque_constant_Nm_per_A=s * base.torque_constant_Nm_per_A)
    assert np.max(np.abs(total_supply_current(one, torque, speed) - i0)) > 1e-3
    with pytest.raises(Exception, match="cannot all be fitted"):
        cal.check_structure(("torque_constant_Nm_per_A", "no_load_current_A", "winding_resistance_ohm"))
    cal.check_structure(("base_load_W", "no_load_current_A", "gearbox_efficiency", "winding_resistance_ohm"))


# --- malformed logs ------------------------------------------------------------------------

GOOD_POSE = "t,x,y\n0.00,0.000,0.000\n0.01,0.001,0.000\n0.02,0.002,0.000\n0.03,0.003,0.0001\n"
GOOD_CURRENT = "t,current\n0.000,0.40\n0.010,0.41\n0.020,0.42\n0.030,0.41\n"


@pytest.mark.parametrize("which, text, expected", [
    ("pose", "t,x\n0.0,0.0\n0.01,0.001\n", "line 1: no column 'y'"),
    ("pose", "t,x,y\n0.00,0,0\n0.02,0.001,0\n0.01,0.002,0\n", "line 4: time not increasing (0.01 after 0.02)"),
    ("pose", "t,x,y\n0.00,0,0\n0.01,0.001,0\n0.01,0.002,0\n", "line 4: time repeated"),
    ("pose", "t,x,y\n0.00,0,0\n0.01,nan,0\n0.02,0.002,0\n", "line 3: x is not a finite number ('nan')"),
    ("pose", "t,x,y\n0.00,0,0\n0.01,,0\n0.02,0.002,0\n", "line 3: x is empty"),
    ("pose", "", "empty file"),
    ("pose", "t,x,y\n", "no data rows"),
    ("pose", "t [min],x,y\n0,0,0\n1,0.001,0\n", "line 1: unknown unit 'min'"),
    ("current", "t,current\n5.0,0.4\n5.1,0.4\n5.2,0.4\n", "do not overlap in time"),
    ("current", "t,amps,marker_2\n0.0,0.4,1\n0.1,0.4,1\n", "line 1: no column 'current'"),
    ("pose", "t,x,y\n0.00,0,0\n0.01,0.001,0,7\n", "line 3: not a well-formed CSV row"),
    ("current", "t,current\n0.0,0.4\n0.1,abc\n", "line 3: current is not a finite number ('abc')"),
])
def test_malformed_logs_are_one_line_naming_file_and_row(capsys, tmp_path, which, text, expected):
    pose, current = tmp_path / "pose.csv", tmp_path / "current.csv"
    pose.write_text(text if which == "pose" else GOOD_POSE, encoding="utf-8")
    current.write_text(text if which == "current" else GOOD_CURRENT, encoding="utf-8")
    code, out, err = run(capsys, "evaluate", "--trajectory", pose, "--current", current, "--radius", "0.6",
                         "--out", tmp_path / "never", "--json")
    assert_one_line_error(code, out, err)
    assert expected in err
    assert f"{which}.csv" in err
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize("argv", [("--time-units", "min"), ("--length-units", "cm")])
def test_unknown_unit_flags_are_refused(capsys, tmp_path, argv):
    (tmp_path / "p.csv").write_text(GOOD_POSE, encoding="utf-8")
    code, out, err = run(capsys, "evaluate", "--trajectory", tmp_path / "p.csv", "--radius", "0.6", *argv)
    assert_one_line_error(code, out, err)


def test_header_unit_against_flag_and_bad_trials_file(capsys, tmp_path):
    (tmp_path / "p.csv").write_text("t [ms],x,y\n0,0,0\n10,0.001,0\n", encoding="utf-8")
    code, out, err = run(capsys, "evaluate", "--trajectory", tmp_path / "p.csv", "--radius", "0.6",
                         "--time-units", "s")
    assert_one_line_error(code, out, err)
    assert "p.csv line 1" in err
    (tmp_path / "trials.toml").write_text('[[trial]]\ngroup = "G3"\nradius_m = 0.6\nrpm = [6, 6, 6]\n'
                                          'pose = "p.csv"\n', encoding="utf-8")
    code, out, err = run(capsys, "evaluate", "--trials", tmp_path / "trials.toml")
    assert_one_line_error(code, out, err)
    assert "trials.toml trial 1 (G3_1): rpm must be a list of 4 numbers" in err


# --- review: hostile logs, physics sanity, warnings -----------------------------------------


def write_text(path, text):
    path.write_text(text, encoding="utf-8")
    return path


def arc_logs(tmp_path, radius=0.6, speed=0.04, current_A=0.5, hz=100.0, t0=3.0):
    """The reference arc itself sampled at hz (the last sample exactly at its end) and a
    constant current over the same span at 1 kHz."""
    duration = 0.5 * math.pi * radius / speed
    t = np.linspace(0.0, duration, round(duration * hz) + 1)
    s = 0.5 * math.pi * t / duration
    pose = {"t": t + t0, "x": radius * np.sin(s), "y": radius - radius * np.cos(s)}
    tc = np.linspace(0.0, duration, round(duration * 1e3) + 1)
    current = {"t": tc + t0, "current": np.full(len(tc), current_A)}
    return (write_csv(tmp_path / "arc_pose.csv", pose, fmt="%.17g"),
            write_csv(tmp_path / "arc_current.csv", current, fmt="%.17g"), duration)


def test_the_reference_arc_itself_scores_zero_error_and_a_quarter_circumference(capsys, tmp_path):
    pose, current, duration = arc_logs(tmp_path)
    got = evaluate_json(capsys, pose, current)
    # on the arc: only the 0.1 mm sampling of the arc's own points is left (at most 0.05 mm)
    assert got["eps_rms_m"] < 5e-5
    # chords of 5 mm on R = 0.6 m fall short of the arc by h^2 / (24 R^2) = 3e-6
    assert got["distance_m"] == pytest.approx(0.5 * math.pi * 0.6, rel=1e-5)
    assert got["completed"] is True and got["swept_angle_deg"] == pytest.approx(90.0, abs=1e-6)
    # a constant current I for T seconds: E = V I T exactly
    assert got["duration_s"] == pytest.approx(duration, rel=1e-12)
    assert got["energy_J"] == pytest.approx(12.0 * 0.5 * duration, rel=1e-12)
    assert got["mean_current_A"] == pytest.approx(0.5, rel=1e-12)
    assert got["warnings"] == []


@pytest.mark.parametrize("which, text, expected", [
    # pandas renames a repeated column to x.1, which was then ignored as an extra column
    ("pose", "t,x,y,x\n0.00,0,0,5\n0.01,0.001,0,5\n", "line 1: column 'x' appears twice"),
    ("pose", "t;x;y\n0;0;0\n0.01;0.001;0\n", "looks semicolon-separated"),
    # a current sensor wired the other way round gave a negative energy and E_dist
    ("current", "t,current\n0.000,-0.40\n0.010,-0.41\n0.020,-0.42\n0.030,-0.41\n", "the mean current over the span"),
    # a path too long to resample: the message named no file
    ("pose", "t,x,y\n0,0,0\n0.01,1e300,0\n", "pose.csv: resample_path"),
])
def test_more_malformed_logs_are_refused_naming_the_file(capsys, tmp_path, which, text, expected):
    pose, current = tmp_path / "pose.csv", tmp_path / "current.csv"
    write_text(pose, text if which == "pose" else GOOD_POSE)
    write_text(current, text if which == "current" else GOOD_CURRENT)
    code, out, err = run(capsys, "evaluate", "--trajectory", pose, "--current", current, "--radius", "0.6",
                         "--out", tmp_path / "never", "--json")
    assert_one_line_error(code, out, err)
    assert expected in err and f"{which}.csv" in err
    assert not (tmp_path / "never").exists()


def test_a_nul_in_a_log_path_is_one_line(capsys, tmp_path):
    write_text(tmp_path / "trials.toml", '[[trial]]\ngroup = "G3"\nradius_m = 0.6\nrpm = [6.0, 6.0, 6.0, 6.0]\n'
                                         'pose = "p\\u0000.csv"\n')
    code, out, err = run(capsys, "evaluate", "--trials", tmp_path / "trials.toml")
    assert_one_line_error(code, out, err)
    assert "cannot be read" in err


def test_a_rover_that_never_moves_says_so_and_json_stays_one_object(capsys, tmp_path):
    pose = write_text(tmp_path / "still.csv", "t,x,y\n" + "".join(f"{k / 100:.2f},0.1,0.2\n" for k in range(300)))
    current = write_text(tmp_path / "c.csv", "t,current\n" + "".join(f"{k / 1e3:.3f},0.3\n" for k in range(3000)))
    code, out, err = run(capsys, "evaluate", "--trajectory", pose, "--current", current, "--radius", "0.6", "--json")
    assert code == 0
    got = json.loads(out)  # stdout holds the one object and nothing else
    assert got["distance_m"] == 0.0 and got["e_dist_J_per_m"] is None
    assert got["energy_J"] == pytest.approx(12.0 * 0.3 * 2.99, rel=1e-12)
    assert "did not move" in got["warnings"][0]
    assert err.startswith("sandsteer: warning: still: the rover did not move") and len(err.splitlines()) == 1
    # at rest with 0.1 mm capture noise D is not 0 but noise: said too
    rng = np.random.default_rng(1)
    noisy = {"t": np.arange(300) / 100.0, "x": 0.1 + rng.normal(0, 1e-4, 300), "y": 0.2 + rng.normal(0, 1e-4, 300)}
    got = evaluate_json(capsys, write_csv(tmp_path / "noisy.csv", noisy), current)
    assert got["distance_m"] > 0 and "capture noise" in got["warnings"][0]


def test_seconds_and_milliseconds_mixed_up_warn(capsys, tmp_path):
    """A pose log in ms read as s next to a current log in s overlaps it in its first four rows:
    scored, but not silently."""
    pose = write_text(tmp_path / "p.csv", "t,x,y\n" + "".join(f"{10 * k},{4e-4 * k:.5f},0\n" for k in range(3001)))
    current = write_text(tmp_path / "c.csv", "t,current\n" + "".join(f"{k / 1e3:.3f},0.3\n" for k in range(30001)))
    code, out, err = run(capsys, "evaluate", "--trajectory", pose, "--current", current, "--radius", "0.6", "--json")
    assert code == 0 and len(out.splitlines()) == 1
    warnings = json.loads(out)["warnings"]
    assert any("covers only 30 s of the 30000 s" in w for w in warnings)
    assert any("time in ms?" in w for w in warnings)
    assert len(err.splitlines()) == len(warnings)
    # millimetres read as metres: a rover at 40 m/s
    pose_mm = write_text(tmp_path / "p_mm.csv", "t,x,y\n" + "".join(f"{k / 100},{0.4 * k:.5f},0\n" for k in range(3001)))
    assert any("lengths in mm?" in w for w in evaluate_json(capsys, pose_mm, current)["warnings"])


def test_a_yaw_in_degrees_read_as_radians_warns_on_align_start(capsys, tmp_path):
    rows = "".join(f"{k / 100:.2f},{4e-4 * k:.5f},0,{yaw}\n" for k in range(300) for yaw in ["90"])
    pose = write_text(tmp_path / "p.csv", "t,x,y,yaw\n" + rows)
    current = write_text(tmp_path / "c.csv", GOOD_CURRENT.replace("0.030", "3.0"))
    got = evaluate_json(capsys, pose, current, "--align-start")
    assert any("in degrees?" in w for w in got["warnings"])
    # declared, 90 deg against a path along +x is still off, and a yaw of 0 rad is not
    write_text(pose, "t,x,y,yaw\n" + rows.replace(",90\n", ",0\n"))
    assert evaluate_json(capsys, pose, current, "--align-start")["warnings"] == []


def test_a_group_that_mixes_configurations_is_refused_and_leaves_no_folder(capsys, tmp_path):
    write_text(tmp_path / "p.csv", GOOD_POSE)
    write_text(tmp_path / "c.csv", GOOD_CURRENT)
    table = '[[trial]]\ngroup = "G3"\nradius_m = {r}\nsteer_deg = [{a}, 12.0]\nrpm = [6.0, 7.2, 4.8, 7.2]\n' \
            'pose = "p.csv"\ncurrent = "c.csv"\n'
    write_text(tmp_path / "mixed.toml", table.format(r=0.6, a=7.0) + table.format(r=0.6, a=5.0))
    code, out, err = run(capsys, "evaluate", "--trials", tmp_path / "mixed.toml", "--out", tmp_path / "new")
    assert_one_line_error(code, out, err)
    assert "G3_2 drives a different command" in err
    # a failure found after the checks (radii mixed) leaves no new folder, and an old one as it was
    write_text(tmp_path / "radii.toml", table.format(r=0.6, a=7.0) + table.format(r=0.9, a=7.0))
    code, out, err = run(capsys, "evaluate", "--trials", tmp_path / "radii.toml", "--out", tmp_path / "new")
    assert_one_line_error(code, out, err)
    assert not (tmp_path / "new").exists()
    (tmp_path / "old").mkdir()
    write_text(tmp_path / "old" / "notes.txt", "mine")
    code, out, err = run(capsys, "evaluate", "--trials", tmp_path / "radii.toml", "--out", tmp_path / "old")
    assert_one_line_error(code, out, err)
    assert [p.name for p in (tmp_path / "old").iterdir()] == ["notes.txt"]


def test_a_calibration_refused_after_the_checks_leaves_no_folder(capsys, tmp_path):
    t = np.arange(0.0, 2.0, 0.001)
    write_csv(tmp_path / "air.csv", {"t": t, "current": np.full(len(t), 0.5)})
    write_text(tmp_path / "trials.toml", '[[trial]]\ngroup = "air"\nair = true\nrpm = [6.0, 6.0, 6.0, 6.0]\n'
                                         'current = "air.csv"\n')
    out = tmp_path / "calib"
    code, stdout, err = run(capsys, "calibrate", "--trials", tmp_path / "trials.toml", "--fit",
                            "base_load,gearbox_efficiency", "--out", out)
    assert_one_line_error(code, stdout, err)
    assert "do not change the modelled current" in err
    assert not out.exists()


def test_a_motor_fit_started_at_the_truth_stays_there(truth):
    """The synthetic logs' own motor, fitted from itself on the true sand: within 2 sigma. The
    torques are sampled every step: at 100 Hz the bin means of the (nonlinear) current came
    out biased by up to 2 mA, and the base load 2 % off (3 sigma)."""
    trials = load_trials(truth["folder"] / "trials.toml")
    evaluated = [evaluate_trial(t) for t in trials]
    rover = coarse_rover(TRUE_MOTOR)
    data, _ = cal.current_data(evaluated, rover, PRESETS["quartz_sand"].with_scale("drfm", TRUE_SCALE), "drfm")
    fit, _ = cal.fit_motor(rover.motor, data)
    for name, value, sigma in zip(fit.names, fit.value, fit.sigma):
        assert abs(value - TRUE_MOTOR[name]) < 2.0 * sigma, name


def test_a_scale_fit_that_ends_on_its_bound_says_so(capsys, truth, tmp_path):
    """Sinkages of 40 mm (centimetres typed as millimetres?) ask for sand ten times softer than
    the search allows: the fit stops at the bound, whose sigma means nothing, and says so."""
    write_text(tmp_path / "p.csv", GOOD_POSE)
    write_text(tmp_path / "trials.toml", '[[trial]]\ngroup = "G3"\nradius_m = 0.6\nsteer_deg = [7.0, 12.0]\n'
                                         'rpm = [6.0, 7.2, 4.8, 7.2]\npose = "p.csv"\n'
                                         'static_sinkage_mm = [40.0, 40.0, 40.0, 40.0]\n')
    code, out, err = run(capsys, "calibrate", "--trials", tmp_path / "trials.toml", "--fit", "scale", "--rover",
                         truth["folder"] / "rover.toml", "--out", tmp_path / "calib", "--json")
    assert code == 0, err
    record = json.loads(out)
    assert record["fits"][0]["parameters"]["scale_N_per_m3"]["change_rel"] == pytest.approx(-0.9, rel=1e-6)
    assert any("reached the bound" in w for w in record["warnings"])


def test_a_trials_file_unit_that_a_header_contradicts_is_refused(capsys, tmp_path):
    """The trials file's units are the caller's, as the flags are: a header that says otherwise
    is an error, not silently overridden either way."""
    write_text(tmp_path / "p.csv", "t,x [m],y [m]\n0,0,0\n0.01,0.001,0\n0.02,0.002,0\n")
    write_text(tmp_path / "trials.toml", 'length_units = "mm"\n[[trial]]\ngroup = "G3"\nradius_m = 0.6\n'
                                         'rpm = [6.0, 6.0, 6.0, 6.0]\npose = "p.csv"\n')
    code, out, err = run(capsys, "evaluate", "--trials", tmp_path / "trials.toml", "--json")
    assert_one_line_error(code, out, err)
    assert "p.csv line 1: column 'x [m]' is in m but mm was given" in err


def test_an_out_folder_given_with_a_trailing_slash_is_written_with_one(capsys, tmp_path):
    """``--out eval/`` (as the README writes it): the messages name ``eval/``, not ``eval//``."""
    pose, current, _ = arc_logs(tmp_path)
    write_text(tmp_path / "trials.toml", f'[[trial]]\ngroup = "A"\nradius_m = 0.6\nrpm = [6, 6, 6, 6]\n'
                                         f'pose = "{pose.name}"\ncurrent = "{current.name}"\n')
    code, out, err = run(capsys, "evaluate", "--trials", tmp_path / "trials.toml", "--out", f"{tmp_path / 'eval'}/")
    assert code == 0, err
    assert f"written       {tmp_path / 'eval'}/ (" in out and "//" not in out


@pytest.mark.parametrize("line, expected", [
    ("steer_deg = [700.0, 0.0]\nrpm = [6.0, 6.0, 6.0, 6.0]", "steering FL 700 deg outside 0-15 deg"),
    ("steer_deg = [20.0, 0.0]\nrpm = [6.0, 6.0, 6.0, 6.0]", "steering FL 20 deg outside 0-15 deg"),
    ("rpm = [6e9, 6.0, 6.0, 6.0]", "wheel speed FL 6e+09 RPM outside -600-600 RPM"),
    ("ratios = [1.0, 1.0, 1.0]\nref_rpm = 1e7", "wheel speed FL 1e+07 RPM"),
])
@pytest.mark.parametrize("simulate", [[], ["--simulate"]], ids=["evaluate", "evaluate --simulate"])
def test_a_trials_file_command_is_checked_as_simulate_checks_its_flags(capsys, tmp_path, line, expected, simulate):
    """The trial's command goes through the check simulate's flags go through (Command.check):
    700 deg or 6e9 RPM used to be scored, and simulated as 'ok'."""
    write_text(tmp_path / "p.csv", GOOD_POSE)
    write_text(tmp_path / "trials.toml", f'[[trial]]\ngroup = "G3"\nradius_m = 0.6\n{line}\npose = "p.csv"\n')
    code, out, err = run(capsys, "evaluate", "--trials", tmp_path / "trials.toml", *simulate, "--out", tmp_path / "o")
    assert_one_line_error(code, out, err)
    assert "trials.toml trial 1 (G3_1)" in err and expected in err
    assert not (tmp_path / "o").exists()


def test_a_trials_file_radius_and_a_single_trial_command_are_checked_too(capsys, tmp_path):
    write_text(tmp_path / "p.csv", GOOD_POSE)
    write_text(tmp_path / "trials.toml", '[[trial]]\ngroup = "G3"\nradius_m = 1e300\nrpm = [6.0, 6.0, 6.0, 6.0]\n'
                                         'pose = "p.csv"\n')
    code, out, err = run(capsys, "evaluate", "--trials", tmp_path / "trials.toml")
    assert_one_line_error(code, out, err)
    assert "trials.toml trial 1 (G3_1)" in err and "0.05-20 m" in err
    code, out, err = run(capsys, "evaluate", "--trajectory", tmp_path / "p.csv", "--radius", "0.6",
                         "--steer-deg", "700", "0", "--rpm", "6", "6", "6", "6")
    assert_one_line_error(code, out, err)
    assert "steering FL 700 deg" in err


def test_a_trials_file_that_points_at_another_file_never_echoes_its_content(capsys, tmp_path):
    """The error about a log without the needed columns quoted its header: a trials file
    pointing at a system file printed that file's first line."""
    write_text(tmp_path / "secret.txt", "root:SECRET-FIRST-LINE:0:0\nmore secrets\n")
    write_text(tmp_path / "trials.toml", '[[trial]]\ngroup = "G3"\nradius_m = 0.6\nrpm = [6.0, 6.0, 6.0, 6.0]\n'
                                         'pose = "secret.txt"\n')
    code, out, err = run(capsys, "evaluate", "--trials", tmp_path / "trials.toml")
    assert_one_line_error(code, out, err)
    assert "secret.txt line 1: no column 't'" in err
    assert "SECRET" not in err and ":0:0" not in err


def test_a_log_that_is_a_folder_or_over_the_size_cap_is_one_line(capsys, tmp_path, monkeypatch):
    import sandsteer.limits as limits

    (tmp_path / "folder.csv").mkdir()
    code, out, err = run(capsys, "evaluate", "--trajectory", tmp_path / "folder.csv", "--radius", "0.6")
    assert_one_line_error(code, out, err)
    assert "folder.csv: is a folder" in err
    write_text(tmp_path / "p.csv", GOOD_POSE)
    monkeypatch.setitem(limits.FILE_SIZE_LIMITS, "log", 50)
    code, out, err = run(capsys, "evaluate", "--trajectory", tmp_path / "p.csv", "--radius", "0.6")
    assert_one_line_error(code, out, err)
    assert "p.csv" in err and "larger than" in err


def test_evaluate_with_nothing_to_evaluate_says_what_is_missing(capsys):
    code, out, err = run(capsys, "evaluate")
    assert_one_line_error(code, out, err)
    assert "nothing to evaluate: give --trajectory" in err and "not both" not in err


def test_an_evaluation_without_figures_removes_those_of_an_earlier_one(capsys, truth, tmp_path):
    out = tmp_path / "eval"
    trials = truth["folder"] / "trials.toml"
    code, _, err = run(capsys, "evaluate", "--trials", trials, "--out", out)
    assert code == 0, err
    assert (out / "paths.png").stat().st_size > 0 and (out / "errors.png").stat().st_size > 0
    code, _, err = run(capsys, "evaluate", "--trials", trials, "--out", out, "--no-figures")
    assert code == 0, err
    assert not (out / "paths.png").exists() and not (out / "errors.png").exists()
    assert (out / "trials.csv").is_file()
