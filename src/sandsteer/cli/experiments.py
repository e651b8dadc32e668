"""``sandsteer evaluate`` and ``sandsteer calibrate`` (SPEC §8): flags, checks, one library call
each (:mod:`sandsteer.experiments.run`), printing. Bad input of any kind is an
:class:`InputError` (one stderr line, exit 2), raised before an output folder is created."""

import json
import math
import sys
from pathlib import Path

from ..errors import InputError
from ..integration import DEFAULT_INTEGRATION
from ..units import LENGTH_UNITS, TIME_UNITS
from .flags import add_json_flag, add_model_flags, add_rover_flag, finite, positive


def add_parsers(sub):
    """The evaluate and calibrate commands; returns their table entries (they draw figures
    into their --out folder unless --no-figures)."""
    ev = sub.add_parser("evaluate", allow_abbrev=False,
                        help="score trial logs (pose, current) like simulations: eps_RMS, D, E_dist (SPEC §8)")
    ev.add_argument("--trajectory", metavar="POSE.csv", help="pose log: t, x, y (optional yaw, z)")
    ev.add_argument("--current", metavar="CURRENT.csv", help="current log: t, current")
    ev.add_argument("--radius", type=positive, help="arc radius [m] of a single trial")
    ev.add_argument("--voltage", type=positive, default=12.0, help="supply voltage [V] of a single trial (default 12)")
    ev.add_argument("--group", help="a single trial's group: a label, or G1..G6 for the study's configuration")
    ev.add_argument("--steer-deg", nargs=2, type=finite, metavar=("FL", "FR"), help="a single trial's steering [deg]")
    ev.add_argument("--rpm", nargs=4, type=finite, metavar=("FL", "FR", "RL", "RR"), help="a single trial's wheel speeds")
    ev.add_argument("--trials", metavar="FILE.toml", help="trials file: many trials, repeats grouped")
    _add_common(ev)
    ev.add_argument("--simulate", action="store_true", help="also simulate each configuration and set it beside")
    ev.add_argument("--out", metavar="DIR", help="write tables, series, summary.json and figures")
    ev.add_argument("--no-figures", action="store_true", help="skip the PNG figures (and remove those an earlier evaluation drew)")
    add_json_flag(ev, "print one JSON object only")

    ca = sub.add_parser("calibrate", allow_abbrev=False,
                        help="fit media scale and motor parameters to trials; write medium.toml and rover.toml")
    ca.add_argument("--trials", required=True, metavar="FILE.toml", help="trials file")
    ca.add_argument("--fit", required=True, metavar="LIST",
                    help="comma list: scale, motor (= base_load,no_load_current), base_load, no_load_current, "
                         "gearbox_efficiency, winding_resistance, torque_constant, driver_efficiency")
    ca.add_argument("--scale-from", choices=("static", "paths", "both"),
                    help="what the scale is fitted to (default: static sinkages where given, else paths)")
    _add_common(ca)
    ca.add_argument("--out", required=True, metavar="DIR", help="write medium.toml, rover.toml, fit.json")
    ca.add_argument("--no-figures", action="store_true", help="skip currents.png (and remove an earlier one)")
    add_json_flag(ca, "print fit.json only")
    return {"evaluate": cmd_evaluate,
            "calibrate": cmd_calibrate}


def _add_common(p):
    p.add_argument("--time-units", choices=tuple(TIME_UNITS), help="time unit of the logs (default: header, else s)")
    p.add_argument("--length-units", choices=tuple(LENGTH_UNITS),
                   help="length unit of the pose log (default: header, else m)")
    p.add_argument("--align-start", action="store_true",
                   help="move each trial so its first pose is the arc start, heading along the tangent")
    add_rover_flag(p)
    add_model_flags(p)
    p.add_argument("--dt", type=positive, default=DEFAULT_INTEGRATION.dt_s,
                   help=f"simulation time step [s] of the default integration (default {DEFAULT_INTEGRATION.dt_s:g})")
    p.add_argument("--allow-out-of-range", action="store_true",
                   help="permit trials steered outside 0-15 deg (as simulate does)")


def _rover(args):
    from ..rover.spec import RoverSpec, load_rover

    return load_rover(args.rover) if args.rover else RoverSpec()


def _medium(args):
    """The medium, after the model and the time step are checked by the record the
    simulations take them in (SimulationSettings), before any log is read or run."""
    from ..rover.simulate import SimulationSettings
    from ..terrain.media import load_medium

    SimulationSettings(dt_s=args.dt, model=args.model)
    return load_medium(args.medium)


def _single_command(args, rover):
    from ..rover.simulate import GROUPS, Command

    if args.group and args.group.upper() in GROUPS and not (args.steer_deg or args.rpm):
        radius, steer, rpm = GROUPS[args.group.upper()]
        return Command(steer, rpm), radius
    if args.steer_deg or args.rpm:
        command = Command(tuple(args.steer_deg or (0.0, 0.0)), tuple(args.rpm or (6.0,) * 4))
        command.check(rover, args.allow_out_of_range)  # as simulate checks its flags
        return command, None
    return None, None


def _num(value, scale=1.0, fmt=".1f"):
    return "n/a" if value is None or (isinstance(value, float) and not math.isfinite(value)) else format(value * scale, fmt)


def cmd_evaluate(args):
    from ..experiments.outputs import json_text, write_evaluation
    from ..experiments.run import evaluate_trials, read_trials, single_trial
    from ..experiments.trials import load_trials

    if (args.trials is None) == (args.trajectory is None):
        raise InputError("give --trajectory (one trial) or --trials FILE.toml (many), not both" if args.trials
                         else "nothing to evaluate: give --trajectory POSE.csv (one trial) or --trials FILE.toml (many)")
    rover = _rover(args)  # checked (and read once) before any log
    if args.trials:
        for flag in ("current", "radius", "steer_deg", "rpm", "group"):
            if getattr(args, flag) is not None:
                raise InputError(f"--{flag.replace('_', '-')} belongs to a single trial; the trials file gives it")
        trials = load_trials(args.trials, rover, args.allow_out_of_range)
        evaluated, _ = read_trials(trials, args.align_start, args.time_units, args.length_units)
    else:
        command, group_radius = _single_command(args, rover)
        radius = args.radius or group_radius
        if radius is None:
            raise InputError("--radius is needed with --trajectory")
        if args.simulate and command is None:
            raise InputError("--simulate with --trajectory needs the configuration: --group G1..G6 or --steer-deg and --rpm")
        trial = single_trial(args.trajectory, args.current, radius, args.voltage, args.time_units, args.length_units,
                             command, args.group or "trial")
        evaluated, _ = read_trials([trial], args.align_start)
    simulate = None
    if args.simulate:
        simulate = (rover, _medium(args), args.model, args.dt)
    if args.out:
        from ..rover.outputs import check_out_dir

        check_out_dir(args.out)
    report = evaluate_trials(evaluated, simulate)
    if args.out:
        write_evaluation(args.out, report, figures=not args.no_figures)
    if args.json:
        if args.trials:
            keys = ("trials", "groups", "savings", "simulated", "path_spacing_m", "aligned")
            print(json.dumps(json.loads(json_text({k: report[k] for k in keys}))))
        else:
            print(json.dumps(json.loads(json_text(report["trials"][0]))))
        _print_warnings(report)
        return 0
    for row in report["trials"]:
        print(f"{row['name']:16s} {row['group']:8s} eps_RMS {_num(row['eps_rms_m'], 1e3)} mm "
              f"({_num(row['eps_rms_rel'], 100, '.2f')} % of R)  D {row['distance_m']:.3f} m  "
              f"E {_num(row['energy_J'])} J  E_dist {_num(row['e_dist_J_per_m'])} J/m  {row['duration_s']:.2f} s"
              + (f"  | simulated eps_RMS {_num(row['sim_eps_rms_m'], 1e3)} mm, "
                 f"E_dist {_num(row['sim_e_dist_J_per_m'])} J/m" if "sim_eps_rms_m" in row else ""))
    if args.trials:
        from ..experiments.outputs import groups_markdown

        print()
        print(groups_markdown(report["groups"], report["savings"]), end="")
    if args.out:
        print(f"written       {Path(args.out)}/ (trials.csv/.parquet, groups.csv/.md, savings.csv, errors.parquet, "
              f"bands.parquet, paths.parquet, summary.json" + ("" if args.no_figures else ", paths.png, errors.png") + ")")
    _print_warnings(report)
    return 0


def _print_warnings(report):
    """The trials' warnings on stderr, one line each (stdout keeps the results, or the one JSON object)."""
    sys.stdout.flush()
    for row in report["trials"]:
        for w in row.get("warnings", ()):
            print(f"sandsteer: warning: {row['name']}: {w}", file=sys.stderr)


def cmd_calibrate(args):
    from ..experiments.calibrate import parse_fit
    from ..experiments.outputs import json_text, write_calibration
    from ..experiments.run import calibrate_trials, fit_lines, read_trials
    from ..experiments.trials import load_trials

    fit_scale, motor_fields = parse_fit(args.fit)
    if args.scale_from and not fit_scale:
        raise InputError("--scale-from applies only when --fit includes scale")
    rover, medium = _rover(args), _medium(args)
    trials = load_trials(args.trials, rover, args.allow_out_of_range)
    evaluated, air = read_trials(trials, args.align_start, args.time_units, args.length_units)
    if fit_scale:
        from ..experiments.run import scale_sources

        scale_sources(trials, evaluated, args.scale_from)  # refused here, before anything runs
    if motor_fields and not any(ev.joined.current_A is not None for ev in evaluated) and not air:
        raise InputError("--fit motor: no trial has a current log")
    from ..rover.outputs import check_out_dir

    check_out_dir(args.out)
    report = calibrate_trials(trials, evaluated, air, rover, medium, args.model, fit_scale, motor_fields,
                              args.scale_from, args.dt, source=str(args.trials))
    write_calibration(args.out, report, figures=not args.no_figures)
    if args.json:
        print(json_text(report["record"]).replace("\n", " ").strip())
        return 0
    print("\n".join(fit_lines(report["fits"])))
    out = Path(args.out)  # "calib/" and "calib" alike: one slash before the file names
    print(f"written       {out}/ (medium.toml, rover.toml, fit.json"
          + (", currents.png" if report["currents"] is not None and not args.no_figures else "") + ")")
    print(f"use           sandsteer simulate --medium {out / 'medium.toml'} --rover {out / 'rover.toml'} ...")
    for w in report["record"]["warnings"]:
        print(f"sandsteer: warning: {w}", file=sys.stderr)
    return 0
