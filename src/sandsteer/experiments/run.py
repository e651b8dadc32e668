"""The two jobs behind ``sandsteer evaluate`` and ``sandsteer calibrate`` (SPEC §8), as library
functions that return plain records for the CLI to print and :mod:`.outputs` to store."""

from dataclasses import replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..integration import DEFAULT_INTEGRATION
from ..task import ArcTask, error_along_path_m
from .evaluate import (
    PATH_SPACING_M,
    error_series,
    evaluate_trial,
    group_error_bands,
    group_table,
    simulate_configuration,
    strategy_savings,
)


#: The command of a group, in its row (groups.csv): steering FL, FR [deg], wheel speeds [RPM].
GROUP_SETTINGS = ("steer_fl_deg", "steer_fr_deg", "rpm_fl", "rpm_fr", "rpm_rl", "rpm_rr")


def _with_units(trial, time_units, length_units):
    return replace(trial, time_units=trial.time_units or time_units, length_units=trial.length_units or length_units)


def read_trials(trials, align_start=False, time_units=None, length_units=None):
    """Evaluate every trial that is not in the air (logs read and checked first, so a bad log
    is refused before anything runs); returns (evaluated trials, (trial, CurrentLog) of the
    trials in the air)."""
    from .logs import read_current_log

    evaluated, air = [], []
    for trial in trials:
        trial = _with_units(trial, time_units, length_units)
        if trial.air:
            air.append((trial, read_current_log(trial.current_path, trial.time_units)))
        else:
            evaluated.append(evaluate_trial(trial, align_start))
    return evaluated, air


def evaluate_trials(evaluated, simulate=None):
    """The evaluation record of evaluated trials: per-trial rows, group rows (mean +- std),
    FS-vs-DS savings, error series and bands, paths; with simulate = (rover, medium, model,
    dt_s), each group's configuration simulated for the mean duration of its repeats, its
    eps_RMS and E_dist beside the measured ones."""
    if not evaluated:
        raise InputError("no trial to evaluate (trials in the air are used by calibrate only)")
    commands = {}
    for ev in evaluated:
        if commands.setdefault(ev.trial.group, ev.trial.command) != ev.trial.command:
            raise InputError(f"group {ev.trial.group}: trial {ev.trial.name} drives a different command from the "
                             "group's first trial (repeats share one configuration; give it another group)")
    scores = [ev.score for ev in evaluated]
    rows = group_table(scores)
    for row in rows:
        # the command the trials file gives the group; a single trial named without one
        # (no --group, --steer-deg or --rpm: no strategy) has none to record
        if row["strategy"] is not None:
            command = commands[row["group"]]
            row.update(zip(GROUP_SETTINGS, (*command.steer_deg, *command.wheel_rpm)))
    trial_rows = [ev.score.contract() for ev in evaluated]
    errors, paths = [], []
    for ev in evaluated:
        t, e = error_series(ev.joined, ev.trial.radius_m)
        errors.append((ev.trial.name, ev.trial.group, t, e))
        paths.append((ev.trial.name, ev.trial.group, ev.joined.time_s, ev.joined.xy_m))
    series = {}
    for _, group, t, e in errors:
        series.setdefault(group, []).append((t, e))
    simulated, simulated_paths, simulated_errors = [], {}, {}
    if simulate is not None:
        from ..rover.simulate import prepare_wheels

        rover, medium, model, dt_s = simulate
        wheels = prepare_wheels(rover)
        for row in rows:
            members = [ev for ev in evaluated if ev.trial.group == row["group"]]
            duration = float(np.mean([ev.joined.duration_s for ev in members]))
            result = simulate_configuration(members[0].trial, rover, medium, duration, model, dt_s, wheels)
            s = result.summary
            row["sim_eps_rms_m"] = s["eps_rms_m"]
            row["sim_eps_rms_rel"] = s["eps_rms_rel"]
            row["sim_e_dist_J_per_m"] = s["e_dist_elec_J_per_m"]
            row["sim_distance_m"] = s["distance_m"]
            row["sim_status"] = s["status"]
            simulated.append({"group": row["group"], "duration_s": duration, **{k: s[k] for k in (
                "status", "eps_rms_m", "eps_rms_rel", "distance_m", "e_dist_elec_J_per_m", "e_dist_mech_J_per_m",
                "energy_elec_J", "steer_deg", "wheel_rpm", "medium", "model")}})
            tr = result.trajectory
            simulated_paths[row["group"]] = (tr["time_s"], np.column_stack((tr["x_m"], tr["y_m"])))
            simulated_errors[row["group"]] = (tr["time_s"], error_along_path_m(
                ArcTask(row["radius_m"]), simulated_paths[row["group"]][1]))
            for trow in trial_rows:
                if trow["group"] == row["group"]:
                    trow["sim_eps_rms_m"] = s["eps_rms_m"]
                    trow["sim_e_dist_J_per_m"] = s["e_dist_elec_J_per_m"]
    return {"trials": trial_rows, "groups": rows, "savings": strategy_savings(rows), "errors": errors,
            "bands": group_error_bands(series), "paths": paths, "simulated_paths": simulated_paths,
            "simulated_errors": simulated_errors,
            "simulated": simulated, "path_spacing_m": PATH_SPACING_M,
            "aligned": bool(evaluated[0].score.aligned)}


def scale_sources(trials, evaluated, scale_from):
    """(static trials, path trials) the scale is fitted to: scale_from static|paths|both|None
    (None: static where any trial has a measured sinkage, else paths)."""
    static = [t for t in trials if t.static_sinkage_m is not None and not t.air]
    if scale_from is None:
        scale_from = "static" if static else "paths"
    if scale_from in ("static", "both") and not static:
        raise InputError("--scale-from static: no trial gives static_sinkage_mm")
    return (static if scale_from in ("static", "both") else [],
            list(evaluated) if scale_from in ("paths", "both") else [])


def calibrate_trials(trials, evaluated, air, rover, medium, model, fit_scale_on, motor_fields, scale_from=None,
                     dt_s=DEFAULT_INTEGRATION.dt_s, source="trials"):
    """Fit the scale and/or motor parameters (see :mod:`.calibrate`); returns the record
    (fit.json), the calibrated medium and rover, and the binned currents of a motor fit."""
    from . import calibrate as cal

    fits, currents = [], None
    record = {"trials": source, "model": model, "fits": []}
    if fit_scale_on:
        static, paths = scale_sources(trials, evaluated, scale_from)
        fit, medium_fit = cal.fit_scale(rover, medium, model, static, paths, dt_s)
        fits.append(fit)
        name = medium.name if medium.name.endswith("_calibrated") else f"{medium.name}_calibrated"
        medium = replace(medium_fit, name=name, source=(
            f"sandsteer calibrate from {source} ({fit.kind}): {model} scale {fit.value[0]:.6g} +- {fit.sigma[0]:.2g} "
            f"N/m^3 (start {fit.start[0]:.6g}). Based on: {medium.source}"))
    if motor_fields:
        data, simulations = cal.current_data(evaluated, rover, medium, model, dt_s, air)
        fit, motor = cal.fit_motor(rover.motor, data, motor_fields, simulations)
        fits.append(fit)
        values = ", ".join(f"{n} {v:.6g} +- {s:.2g}" for n, v, s in zip(fit.names, fit.value, fit.sigma))
        motor = replace(motor, source=f"sandsteer calibrate from {source} (binned supply current): {values}. "
                                      f"Others as before: {rover.motor.source}")
        currents = {"trial": [d.name for d in data for _ in d.measured_A],
                    "measured_A": np.concatenate([d.measured_A for d in data]),
                    "before_A": cal.modelled_current(rover.motor, data), "after_A": cal.modelled_current(motor, data)}
        rover = replace(rover, motor=motor)
    record["fits"] = [f.to_dict() for f in fits]
    record["warnings"] = [w for f in fits for w in f.warnings]
    return {"record": record, "medium": medium, "rover": rover, "fits": fits, "currents": currents}


def fit_lines(fits):
    """Human-readable lines of the fits: value +- sigma, change, RMS residual before -> after."""
    lines = []
    for f in fits:
        lines.append(f"{f.kind}: RMS residual {f.rms_before:.4g} -> {f.rms_after:.4g} {f.residual_unit} "
                     f"({f.residuals} residuals, {f.simulations} simulations)")
        for n, s, v, e in zip(f.names, f.start, f.value, f.sigma):
            change = f"{100 * (v / s - 1):+.1f} %" if s else "n/a"
            lines.append(f"  {n:26s} {v:.6g} +- {e:.2g}  (start {s:.6g}, {change})")
        if len(f.names) > 1:
            pairs = [(f.names[i], f.names[j], f.correlation[i][j]) for i in range(len(f.names))
                     for j in range(i + 1, len(f.names))]
            lines.append("  correlations: " + ", ".join(f"{a}/{b} {r:+.3f}" for a, b, r in pairs))
        lines += [f"  warning: {w}" for w in f.warnings]
    return lines


def single_trial(pose_path, current_path, radius_m, voltage_V, time_units, length_units, command=None, group="trial"):
    """A :class:`~.trials.Trial` of logs named on the command line."""
    from ..rover.simulate import Command
    from .trials import Trial, infer_strategy

    strategy = None if command is None else infer_strategy(command.steer_deg)
    return Trial(name=Path(pose_path).stem, group=group, radius_m=radius_m, command=command or Command(),
                 voltage_V=voltage_V, pose_path=Path(pose_path),
                 current_path=None if current_path is None else Path(current_path),
                 time_units=time_units, length_units=length_units, strategy=strategy)
