"""Command line: ``sandsteer force | wheel | sinkage | simulate | optimize | select | compare | evaluate |
calibrate | report``.

Each command parses and checks its flags, calls one library function and prints. Bad input
of any kind ends in exactly one line on stderr and exit status 2; a disk that refuses a write
(full, over quota, read-only) in one line and exit status 1. The heavy libraries (Numba, SciPy,
pandas, Matplotlib, trimesh, Dask) are imported inside the commands that need them, after the
checks that the flags alone decide.
"""

import argparse
import dataclasses
import errno
import math
import os
import signal
import sys
import threading
import time
import warnings
from pathlib import Path

from .errors import InputError, SweepError
from .jsonout import dumps

EXIT_USAGE = 2
WHEEL_NAMES = ("smooth", "spiral", "grouser")


class _UsageError(Exception):
    pass


class _Exit(Exception):
    """--help or --version has been answered: the command ends with this status."""

    def __init__(self, status):
        self.status = status


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage and exiting."""

    def error(self, message):
        raise _UsageError(f"{self.prog}: {message}")

    def exit(self, status=0, message=None):
        if message:
            sys.stderr.write(message)
        raise _Exit(status)


class _VersionAction(argparse.Action):
    """--version: the installed version (looked up only when asked: importlib.metadata is slow)."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, help="print the version and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"sandsteer {_version()}")
        parser.exit()


def _version():
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("sandsteer")
    except PackageNotFoundError:  # run from a source tree that is not installed
        from . import __version__

        return __version__


def _finite(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def _non_negative(text):
    value = _finite(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must not be negative: {text!r}")
    return value


def _positive(text):
    value = _finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive: {text!r}")
    return value


def _add_wheel_flags(p):
    p.add_argument("--wheel", default="spiral", metavar="smooth|spiral|grouser|PATH",
                   help="built-in wheel or a mesh file (STL, OBJ, PLY); default spiral")
    p.add_argument("--mesh-units", choices=("m", "mm"), default="m", help="length unit of a mesh file (default m)")
    p.add_argument("--axle", choices=("x", "y", "z"), default="y", help="axle axis of a mesh file (default y)")
    p.add_argument("--centre-mm", nargs=3, type=_finite, metavar=("X", "Y", "Z"),
                   help="axle centre in file coordinates [mm]; default the bounding-box centre")


def _add_medium_flags(p):
    p.add_argument("--model", default="drfm", help="force model: drfm (default) or rft3d")
    p.add_argument("--medium", default="quartz_sand", metavar="NAME|FILE.toml", help="medium preset or TOML file")
    p.add_argument("--scale", type=_positive, metavar="N_PER_M3",
                   help="media scale [N/m^3]: zeta for drfm, xi_n for rft3d (overrides the medium)")
    p.add_argument("--no-dynamic", action="store_true", help="switch off the dynamic term (SPEC §4.3)")
    _add_ramp_flag(p)


def _add_ramp_flag(p, quadrature_default="centroid"):
    p.add_argument("--leading-ramp-deg", type=_non_negative, default=None, metavar="DEG",
                   help="theta_0 of the leading ramp, SPEC §4 step 3 [deg]; overrides the medium's "
                        "(0: the sharp rule of the published models)")
    p.add_argument("--quadrature", choices=("centroid", "clipped"), default=quadrature_default,
                   help="per-triangle rule, SPEC §4 step 3: centroid (default) or clipped (each triangle cut at "
                        "the surface and at n.v = 0)")


def _parser():
    parser = _Parser(prog="sandsteer", allow_abbrev=False, description="Wheel-sand forces on rover wheel meshes (DRFM, 3D-RFT).")
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", required=True)

    force = sub.add_parser("force", allow_abbrev=False, help="force and moment of the sand on a wheel in one state")
    _add_wheel_flags(force)
    _add_medium_flags(force)
    force.add_argument("--sinkage-mm", type=_non_negative, default=8.0,
                       help="depth of the wheel's lowest point below the surface (default 8)")
    force.add_argument("--spin-deg", type=_finite, default=0.0, help="spin angle phi (default 0)")
    force.add_argument("--rpm", type=_finite, default=6.0, help="spin rate, positive rolls forward (default 6)")
    force.add_argument("--slip", type=_finite, default=None,
                       help="longitudinal slip s = 1 - v_x/(omega R) (default 0.2)")
    for axis in "xyz":
        force.add_argument(f"--v{axis}-mm-s", type=_finite, default=None,
                           help=f"wheel-centre velocity {axis} [mm/s] (velocity mode)")
    force.add_argument("--json", action="store_true", help="print JSON only")

    wheel = sub.add_parser("wheel", allow_abbrev=False, help="generate or load a wheel, report it, check its resolution, export it")
    wheel.add_argument("--type", choices=WHEEL_NAMES, default=None, help="built-in wheel (default spiral)")
    _add_wheel_flags(wheel)
    wheel.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                       help="generator parameter, e.g. --set lugs=8 --set twist_deg=20 (repeatable)")
    wheel.add_argument("--export", metavar="FILE.stl", help="write the mesh as STL [m]")
    wheel.add_argument("--refine", type=_positive, metavar="K",
                       help="the same built-in wheel with about K times the triangles (every resolution "
                            "parameter scaled together), e.g. a reference mesh for a convergence check")
    wheel.add_argument("--no-check", action="store_true", help="skip the resolution check")
    wheel.add_argument("--allow-large-mesh", action="store_true",
                       help="build meshes above 2,000,000 triangles (the resolution check builds 4x the wheel's)")
    wheel.add_argument("--json", action="store_true", help="print JSON only")

    sinkage = sub.add_parser("sinkage", allow_abbrev=False, help="static sinkage of a wheel under a vertical load")
    _add_wheel_flags(sinkage)
    _add_medium_flags(sinkage)
    sinkage.add_argument("--load-n", type=_positive, default=7.36,
                         help="vertical load on the wheel [N] (default 7.36: a quarter of 3 kg)")
    sinkage.add_argument("--rpm", type=_finite, default=0.0, help="spin rate (default 0: pressing straight down)")
    sinkage.add_argument("--slip", type=_finite, default=0.2, help="slip when spinning (default 0.2)")
    sinkage.add_argument("--spin-deg", type=_finite, default=0.0, help="spin angle phi (default 0)")
    sinkage.add_argument("--json", action="store_true", help="print JSON only")
    simulate = sub.add_parser("simulate", allow_abbrev=False,
                              help="simulate the rover driving a steering command on the reference arc")
    simulate.add_argument("--group", help="one of the study's configurations G1..G6 (SPEC §7)")
    simulate.add_argument("--radius", type=_positive, help="arc radius [m] (default 0.6, or the group's)")
    simulate.add_argument("--steer-deg", nargs=2, type=_finite, metavar=("FL", "FR"), help="steering angles [deg]")
    simulate.add_argument("--rpm", nargs=4, type=_finite, metavar=("FL", "FR", "RL", "RR"), help="wheel speeds [RPM]")
    simulate.add_argument("--ratios", nargs=3, type=_finite, metavar=("FR", "RL", "RR"),
                          help="speed ratios to the FL wheel at --ref-rpm")
    simulate.add_argument("--ref-rpm", type=_finite, default=6.0, help="FL wheel speed with --ratios (default 6)")
    simulate.add_argument("--rover", metavar="FILE.toml", help="rover description (default: the study's robot)")
    simulate.add_argument("--wheel", metavar="smooth|spiral|grouser|PATH",
                          help="replace the rover's wheels: a built-in wheel or a mesh file (left-hand wheel)")
    simulate.add_argument("--mesh-units", choices=("m", "mm"), default="m", help="length unit of a mesh file")
    simulate.add_argument("--axle", choices=("x", "y", "z"), default="y", help="axle axis of a mesh file")
    simulate.add_argument("--centre-mm", nargs=3, type=_finite, metavar=("X", "Y", "Z"),
                          help="axle centre in file coordinates [mm]; default the bounding-box centre")
    simulate.add_argument("--print-rover", action="store_true", help="print the resolved rover TOML and exit")
    simulate.add_argument("--model", default="drfm", help="force model: drfm (default) or rft3d")
    simulate.add_argument("--medium", default="quartz_sand", metavar="NAME|FILE.toml", help="medium preset or TOML file")
    _add_ramp_flag(simulate)
    simulate.add_argument("--initial-sinkage-mm", nargs=4, type=_non_negative, metavar=("FL", "FR", "RL", "RR"),
                          help="measured static sinkage of each wheel, instead of solving the equilibrium")
    simulate.add_argument("--duration", type=_positive, help="T_max [s] (default twice the no-slip arc time)")
    simulate.add_argument("--dt", type=_positive, default=0.002, help="time step [s] (default 0.002)")
    simulate.add_argument("--no-stop-at-sector", action="store_true", help="run the whole duration")
    simulate.add_argument("--raw-contact", action="store_true",
                          help="no contact low-pass: plain semi-implicit Euler on the raw sand forces")
    simulate.add_argument("--no-rest-hold", action="store_true",
                          help="no rest hold: a parked rover (every wheel still) feels the raw RFT rest forces")
    simulate.add_argument("--integrator", choices=("semi-implicit", "linearly-implicit"), default="semi-implicit",
                          help="velocity update: semi-implicit Euler (default) or linearly implicit Euler with the "
                               "sand's velocity sensitivity (SPEC §5 'Step size'; use with --raw-contact)")
    simulate.add_argument("--jacobian-every", type=int, default=1, metavar="N",
                          help="linearly-implicit: steps between refreshes of the sensitivity (default 1)")
    simulate.add_argument("--sample-hz", type=_positive, default=100.0, help="trajectory sampling (default 100)")
    simulate.add_argument("--no-dynamic", action="store_true", help="switch off the dynamic term (SPEC §4.3)")
    simulate.add_argument("--allow-out-of-range", action="store_true", help="permit steering outside 0-15 deg")
    simulate.add_argument("--out", metavar="DIR", help="write trajectory.parquet, summary.json, forces.png, trajectory.png")
    simulate.add_argument("--json", action="store_true", help="print the summary as JSON only")

    optimize = sub.add_parser("optimize", allow_abbrev=False,
                              help="Sobol sweep of steering strategies on one arc, then selection (SPEC §7)")
    optimize.add_argument("--out", required=True, metavar="DIR", help="sweep folder (resumed when it holds this sweep)")
    _add_sweep_flags(optimize)
    optimize.add_argument("--fresh", action="store_true", help="remove what a sweep wrote in DIR and start over")
    _add_selection_flags(optimize)

    select = sub.add_parser("select", allow_abbrev=False, help="select again on a sweep folder (no sweep runs; the optimum is simulated again only when another run is chosen)")
    select.add_argument("dir", metavar="DIR", help="sweep folder written by optimize")
    _add_selection_flags(select)

    compare = sub.add_parser("compare", allow_abbrev=False,
                             help="front steering against differential steering, optimised per radius")
    compare.add_argument("--radii", nargs="+", type=_positive, metavar="R", help="arc radii [m] (default 0.45 0.6 0.9)")
    compare.add_argument("--out", required=True, metavar="DIR", help="study folder: one sweep folder per radius and strategy")
    _add_sweep_flags(compare, radius=False, strategy=False)
    _add_selection_flags(compare)
    from .experiments.cli import add_parsers as _add_experiment_parsers

    _add_experiment_parsers(sub, _finite, _positive)  # evaluate, calibrate (SPEC §8)
    report = sub.add_parser("report", allow_abbrev=False,
                            help="tables and figures of compare/optimize/simulate/evaluate folders as an HTML page")
    report.add_argument("dirs", nargs="+", metavar="DIR", help="folders written by compare, optimize, select, "
                        "simulate, evaluate or calibrate (any mix)")
    report.add_argument("--out", required=True, metavar="DIR", help="report folder (index.html, tables/, figures/)")
    return parser


def _add_sweep_flags(p, radius=True, strategy=True):
    p.add_argument("--config", metavar="FILE.toml", help="any of these options as TOML keys (flags override it)")
    if radius:
        p.add_argument("--radius", type=_positive, help="arc radius [m] (required for a new sweep)")
    if strategy:
        p.add_argument("--strategy", choices=("fs", "ds"), help="fs: all five free (default); ds: no steering")
    p.add_argument("--samples", type=int, help="Sobol points (default 8000)")
    p.add_argument("--seed", type=int, help="Sobol scrambling seed (default 0)")
    p.add_argument("--range", nargs=3, action="append", metavar=("NAME", "LO", "HI"),
                   help="range of a parameter (steer_fl_deg, steer_fr_deg, ratio_fr, ratio_rl, ratio_rr), repeatable")
    p.add_argument("--prune", action="store_true", default=None,
                   help="stop runs whose eps_RMS provably exceeds eps_acc (recorded as pruned)")
    p.add_argument("--workers", type=int, help="processes (default: every core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster of this scheduler (tcp://host:8786)")
    p.add_argument("--cluster", choices=("local",),
                   help="local: start a Dask LocalCluster of --workers processes on this machine")
    p.add_argument("--rover", metavar="FILE.toml", help="rover description (default: the study's robot)")
    p.add_argument("--wheel", metavar="smooth|spiral|grouser|PATH", help="replace the rover's wheels")
    p.add_argument("--mesh-units", choices=("m", "mm"), help="length unit of a mesh file (default m)")
    p.add_argument("--axle", choices=("x", "y", "z"), help="axle axis of a mesh file (default y)")
    p.add_argument("--centre-mm", nargs=3, type=_finite, metavar=("X", "Y", "Z"), help="axle centre of a mesh file [mm]")
    p.add_argument("--medium", metavar="NAME|FILE.toml", help="medium preset or TOML file (default quartz_sand)")
    _add_ramp_flag(p, quadrature_default=None)
    p.add_argument("--model", help="force model: drfm (default) or rft3d")
    p.add_argument("--duration", type=_positive, help="T_max [s] (default twice the no-slip arc time)")
    p.add_argument("--dt", type=_positive, help="time step [s] (default 0.002)")
    p.add_argument("--ref-rpm", type=_positive, help="FL wheel speed the ratios multiply (default 6)")
    p.add_argument("--no-dynamic", action="store_true", default=None, help="switch off the dynamic term")
    p.add_argument("--allow-out-of-range", action="store_true", default=None, help="permit steering ranges beyond 0-15 deg")


def _add_selection_flags(p):
    p.add_argument("--eps-acc", type=_positive, metavar="M", help="accuracy threshold eps_acc [m]")
    p.add_argument("--eps-acc-rel", type=_positive, metavar="FRACTION",
                   help="accuracy threshold as a fraction of R (default 0.05)")
    p.add_argument("--objective", choices=("elec", "mech"), help="energy per metre to minimise (default elec)")
    p.add_argument("--allow-incomplete", action="store_true", default=None, help="also select runs that did not finish the arc")
    p.add_argument("--refine", action="store_true", default=None, help="local search (COBYLA) from the best feasible runs")
    p.add_argument("--refine-budget", type=int, metavar="N", help="extra simulations for --refine (default 200)")
    p.add_argument("--no-figures", action="store_true", default=None, help="skip the figures")
    p.add_argument("--json", action="store_true", help="print best.json (compare: the comparison) only")


# --- shared resolution of flags into library objects ---------------------------------------


def _generator(name, settings=()):
    from .geometry.wheels import WHEEL_TYPES

    cls = WHEEL_TYPES[name]
    known = {f.name: f for f in dataclasses.fields(cls)}
    values = {}
    for item in settings:
        key, sep, text = item.partition("=")
        if not sep or key not in known:
            raise InputError(f"--set {item}: expected FIELD=VALUE with FIELD one of {', '.join(known)}")
        kind = type(known[key].default)
        try:
            if kind is bool:
                if text.lower() not in ("true", "false", "1", "0"):
                    raise ValueError
                values[key] = text.lower() in ("true", "1")
            else:
                values[key] = kind(text)
        except ValueError:
            raise InputError(f"--set {item}: {key} needs a {kind.__name__}") from None
    return cls(**values)


def _mesh(args, settings=()):
    """(mesh, generator or None) for --wheel/--type and the import flags."""
    from .geometry.io import load_mesh

    name = getattr(args, "type", None) or args.wheel
    if name in WHEEL_NAMES:
        generator = _generator(name, settings)
        return generator.mesh(getattr(args, "allow_large_mesh", False)), generator
    if settings:
        raise InputError("--set applies to built-in wheels only")
    return load_mesh(name, args.mesh_units, args.axle, args.centre_mm), None


def _medium(args):
    from .limits import MAX_SCALE_N_PER_M3
    from .terrain.media import MODELS, load_medium

    if args.model not in MODELS:
        raise InputError(f"unknown force model {args.model!r} (choose from {', '.join(MODELS)})")
    medium = load_medium(args.medium)
    if args.scale is not None:
        if not args.scale <= MAX_SCALE_N_PER_M3:
            raise InputError(f"--scale {args.scale:g}: outside (0, {MAX_SCALE_N_PER_M3:g}] N/m^3")
        medium = medium.with_scale(args.model, args.scale)
    if args.leading_ramp_deg is not None:
        medium = medium.with_overrides(leading_ramp_deg=args.leading_ramp_deg)
    return medium


def _check_wheel_state(args, mesh):
    """Refuse a wheel state of ``force`` or ``sinkage`` whose force would not be finite or
    mean anything, naming the flag and the range it accepts (sandsteer.limits)."""
    import numpy as np

    from .limits import MAX_SPEED_M_S, MAX_WHEEL_RPM, SLIP_RANGE

    if not abs(args.rpm) <= MAX_WHEEL_RPM:
        raise InputError(f"--rpm {args.rpm:g}: outside -{MAX_WHEEL_RPM:g}-{MAX_WHEEL_RPM:g} RPM")
    if args.slip is not None and not SLIP_RANGE[0] <= args.slip <= SLIP_RANGE[1]:
        raise InputError(f"--slip {args.slip:g}: outside {SLIP_RANGE[0]:g} to {SLIP_RANGE[1]:g}")
    # a body buried deeper than it is large asks no wheel question (1e308 mm gave Infinity)
    size_mm = 1e3 * float(np.ptp(mesh.vertices, axis=0).max())
    if getattr(args, "sinkage_mm", None) is not None and not args.sinkage_mm <= size_mm:
        raise InputError(f"--sinkage-mm {args.sinkage_mm:g}: outside 0-{size_mm:.4g} mm (the mesh's largest extent)")
    for axis in "xyz":
        value = getattr(args, f"v{axis}_mm_s", None)
        if value is not None and not abs(value) <= 1e3 * MAX_SPEED_M_S:
            raise InputError(f"--v{axis}-mm-s {value:g}: outside -{1e3 * MAX_SPEED_M_S:g}-{1e3 * MAX_SPEED_M_S:g} mm/s")


def _vec(values, digits=6):
    """A vector for people: components below 1e-9 of the largest are round-off (the mirror
    symmetry of a wheel cancels to about 1e-17 of it) and are shown as 0."""
    floor = 1e-9 * max((abs(v) for v in values), default=0.0)
    return "(" + ", ".join(f"{(v if abs(v) >= floor else 0.0):+.{digits}g}" for v in values) + ")"


# --- commands --------------------------------------------------------------------------------


def _cmd_force(args):
    from .force import PreparedWheel, WheelState, evaluate_wrench

    velocity_given = any(getattr(args, f"v{a}_mm_s") is not None for a in "xyz")
    if velocity_given and args.slip is not None:
        raise InputError("--slip cannot be combined with --vx-mm-s/--vy-mm-s/--vz-mm-s (choose slip or velocity)")
    medium = _medium(args)
    mesh, _ = _mesh(args)
    _check_wheel_state(args, mesh)
    wheel = PreparedWheel.from_mesh(mesh)
    spin = math.radians(args.spin_deg)
    omega = args.rpm * 2.0 * math.pi / 60.0
    sinkage_m = args.sinkage_mm * 1e-3
    if velocity_given:
        velocity = tuple((getattr(args, f"v{a}_mm_s") or 0.0) * 1e-3 for a in "xyz")
        state = WheelState.from_sinkage(wheel, sinkage_m, spin, omega, velocity)
        slip = None
    else:
        slip = 0.2 if args.slip is None else args.slip
        state = WheelState.rolling(wheel, sinkage_m, args.rpm, slip, spin)
    wrench = evaluate_wrench(wheel, state, medium, args.model, dynamic=not args.no_dynamic, quadrature=args.quadrature)
    result = {
        "force_N": list(wrench.force_N),
        "moment_Nm": list(wrench.moment_Nm),
        "drive_torque_Nm": wrench.drive_torque_Nm,
        "triangles": wrench.triangles,
        "buried_triangles": wrench.buried_triangles,
        "model": args.model,
        "medium": medium.name,
        "scale_N_per_m3": medium.scale(args.model),
        "dynamic": not args.no_dynamic,
        "leading_ramp_deg": medium.leading_ramp_deg,
        "quadrature": args.quadrature,
        "sinkage_mm": args.sinkage_mm,
        "spin_deg": args.spin_deg,
        "rpm": args.rpm,
        "slip": slip,
        "velocity_mm_s": [v * 1e3 for v in state.velocity_m_s],
        "centre_height_mm": state.centre_z_m * 1e3,
    }
    if args.json:
        print(dumps(result))
        return 0
    counted = "buried" if args.quadrature == "centroid" else "with a buried, leading part"
    print(f"wheel     {mesh.name}: {wrench.triangles} triangles, {wrench.buried_triangles} {counted}")
    print(f"model     {args.model}, medium {medium.name} (scale {medium.scale(args.model):.4g} N/m^3), "
          f"dynamic term {'off' if args.no_dynamic else 'on'}, leading ramp {medium.leading_ramp_deg:g} deg, "
          f"{args.quadrature} quadrature")
    motion = f"slip {slip:g}" if slip is not None else "velocity mode"
    print(f"state     sinkage {args.sinkage_mm:g} mm, spin {args.spin_deg:g} deg, {args.rpm:g} RPM, {motion}, "
          f"centre velocity {_vec(result['velocity_mm_s'], 4)} mm/s")
    print("frame     wheel frame: x rolling direction, y axle to the left, z up; moment about the wheel centre")
    print(f"force     {_vec(wrench.force_N)} N")
    print(f"moment    {_vec(wrench.moment_Nm)} N m")
    print(f"drive torque the motor supplies: {wrench.drive_torque_Nm:+.6g} N m")
    return 0


def _cmd_wheel(args):
    from .geometry.io import export_stl
    from .resolution import check_resolution
    from .terrain.media import PRESETS

    if (args.type or args.wheel) in WHEEL_NAMES and not args.allow_large_mesh:
        from .geometry.wheels import check_triangles, refined_by_triangles
        from .limits import MAX_TRIANGLES

        generator = _generator(args.type or args.wheel, args.set)
        if args.refine is not None:  # the wheel that is built is the refined one
            generator = refined_by_triangles(generator, args.refine)
        check_triangles(generator)  # refused before anything is built or exported
        fine = generator.refined().triangle_count()
        if not args.no_check and fine > MAX_TRIANGLES:
            raise InputError(f"the resolution check builds the wheel with 4x its triangles ({fine:,}), more than the "
                             f"{MAX_TRIANGLES:,} sandsteer builds: --no-check skips it, --allow-large-mesh builds it")
    mesh, generator = _mesh(args, args.set)
    if args.refine is not None:
        from .geometry.wheels import refined_by_triangles

        if generator is None:
            raise InputError("--refine applies to built-in wheels only (a mesh file cannot be refined)")
        generator = refined_by_triangles(generator, args.refine)
        mesh = generator.mesh(args.allow_large_mesh)
    if args.export:
        export_stl(mesh, args.export)
    result = {
        "wheel": mesh.name,
        "parameters": dataclasses.asdict(generator) if generator else None,
        "triangles": mesh.triangle_count,
        "surface_area_m2": mesh.surface_area_m2,
        "volume_m3": mesh.volume_m3,
        "outer_radius_m": mesh.outer_radius_m,
        "width_m": mesh.width_m,
        "exported": args.export,
        "resolution_check": None,
    }
    if generator is not None and not args.no_check:
        (check,) = check_resolution(generator, PRESETS["quartz_sand"], allow_large_mesh=args.allow_large_mesh)
        result["resolution_check"] = {
            "sinkage_m": check.sinkage_m, "rpm": 6.0, "slip": 0.2, "model": "drfm", "medium": "quartz_sand",
            "refined_triangles": check.refined_triangles,
            "change_force_z": check.change_force_z, "change_moment_y": check.change_moment_y,
            "converged": check.converged,
        }
    if args.json:
        print(dumps(result))
        return 0
    print(f"wheel         {mesh.name}")
    if generator is not None:
        print("parameters    " + ", ".join(f"{k}={v}" for k, v in dataclasses.asdict(generator).items()))
    print(f"triangles     {mesh.triangle_count}")
    print(f"surface area  {mesh.surface_area_m2 * 1e4:.2f} cm^2   volume {mesh.volume_m3 * 1e6:.2f} cm^3")
    print(f"outer radius  {mesh.outer_radius_m * 1e3:.2f} mm   width {mesh.width_m * 1e3:.2f} mm")
    check = result["resolution_check"]
    if check is None:
        why = "skipped (--no-check)" if generator is not None else "not available for a mesh file (it cannot be refined)"
        print(f"resolution    {why}")
    else:
        verdict = "converged" if check["converged"] else "NOT converged"
        print(f"resolution    against 4x triangles ({check['refined_triangles']}) at 8 mm sinkage, 6 RPM, slip 0.2, "
              f"lug-pitch average: F_z {100 * check['change_force_z']:+.2f} %, "
              f"M_y {100 * check['change_moment_y']:+.2f} % -> {verdict} (limit 1 %)")
    if args.export:
        print(f"exported      {args.export} (STL, metres)")
    return 0


def _cmd_sinkage(args):
    from .force import PreparedWheel, static_sinkage

    medium = _medium(args)
    mesh, _ = _mesh(args)
    _check_wheel_state(args, mesh)
    wheel = PreparedWheel.from_mesh(mesh)
    sinkage = static_sinkage(wheel, args.load_n, medium, args.model, args.rpm, args.slip,
                             math.radians(args.spin_deg), dynamic=not args.no_dynamic, quadrature=args.quadrature)
    result = {"sinkage_mm": sinkage * 1e3, "load_N": args.load_n, "model": args.model, "medium": medium.name,
              "rpm": args.rpm, "triangles": mesh.triangle_count}
    if args.json:
        print(dumps(result))
    else:
        motion = "pressing straight down" if args.rpm == 0 else f"{args.rpm:g} RPM at slip {args.slip:g}"
        print(f"static sinkage {sinkage * 1e3:.3f} mm under {args.load_n:g} N ({mesh.name}, {args.model}, "
              f"{medium.name}, {motion})")
    return 0


def _cmd_simulate(args):
    from .rover.groups import GROUPS

    # what the flags alone decide is refused before the simulator (Numba, SciPy) is imported
    if args.group is not None:
        if args.group.upper() not in GROUPS:
            raise InputError(f"unknown group {args.group!r} (choose from {', '.join(GROUPS)})")
        if args.steer_deg or args.rpm or args.ratios:
            raise InputError("--group sets steering and speeds: leave out --steer-deg, --rpm and --ratios")
    elif args.rpm and args.ratios:
        raise InputError("give wheel speeds as --rpm or as --ratios, not both")
    from .rover.spec import RoverSpec, load_rover

    rover = load_rover(args.rover) if args.rover else RoverSpec()
    if args.wheel is not None:
        from .geometry.io import FileWheel

        wheel = _generator(args.wheel) if args.wheel in WHEEL_NAMES else FileWheel(
            args.wheel, args.mesh_units, args.axle, tuple(args.centre_mm) if args.centre_mm else None)
        wheel.mesh()  # a bad file is refused here, before anything runs
        rover = dataclasses.replace(rover, wheel=wheel)
    if args.print_rover:
        print("# keys a rover file leaves out come from the default rover (sandsteer simulate --print-rover)")
        print(rover.to_toml(), end="")
        return 0
    from .rover.simulate import Command, SimulationSettings, simulate
    from .task import ArcTask
    from .terrain.media import MODELS, load_medium

    if args.model not in MODELS:
        raise InputError(f"unknown force model {args.model!r} (choose from {', '.join(MODELS)})")
    medium = load_medium(args.medium)
    if args.leading_ramp_deg is not None:
        medium = medium.with_overrides(leading_ramp_deg=args.leading_ramp_deg)
    if args.group is not None:
        radius, steer, rpm = GROUPS[args.group.upper()]
        command = Command(steer, rpm)
        radius = args.radius or radius
    else:
        steer = tuple(args.steer_deg) if args.steer_deg else (0.0, 0.0)
        if args.ratios:
            command = Command.from_ratios(steer, args.ratios, args.ref_rpm)
        else:
            command = Command(steer, tuple(args.rpm) if args.rpm else (args.ref_rpm,) * 4)
        radius = args.radius or 0.6
    settings = SimulationSettings(
        dt_s=args.dt, duration_s=args.duration, stop_at_sector=not args.no_stop_at_sector,
        contact_filter_s=0.0 if args.raw_contact else SimulationSettings.contact_filter_s,
        rest_hold_m_s=0.0 if args.no_rest_hold else SimulationSettings.rest_hold_m_s,
        sample_hz=args.sample_hz, model=args.model, dynamic=not args.no_dynamic, quadrature=args.quadrature,
        integrator=args.integrator, jacobian_every=args.jacobian_every)
    task = ArcTask(radius)
    # everything that can be refused is checked before the output folder is created
    command.check(rover, args.allow_out_of_range)
    if args.initial_sinkage_mm and max(args.initial_sinkage_mm) * 1e-3 >= rover.wheel_radius_m:
        raise InputError("--initial-sinkage-mm: a sinkage is deeper than the wheel radius")
    if settings.duration_s is None:
        from .rover.simulate import default_duration_s

        default_duration_s(task, command, rover.wheel_radius_m)
    if args.out:
        from .rover.outputs import check_run_out_dir

        check_run_out_dir(args.out)  # created only when its files are written
    wheels = equilibrium = None
    if args.initial_sinkage_mm:
        from .rover.simulate import equilibrium_from_sinkage, prepare_wheels

        wheels = prepare_wheels(rover)
        equilibrium = equilibrium_from_sinkage(rover, wheels, medium, [v * 1e-3 for v in args.initial_sinkage_mm],
                                               settings.model, tuple(math.radians(a) for a in command.steer_deg),
                                               settings.quadrature)
    result = simulate(rover, medium, command, task, settings, wheels=wheels, equilibrium=equilibrium,
                      allow_out_of_range=args.allow_out_of_range, progress=_RunProgress())
    from .rover.outputs import provenance

    recorded = provenance(rover, medium, settings.model)  # in summary.json and --json alike
    if args.out:
        from .rover.outputs import write_run

        write_run(result, task, args.out, recorded)
    s = {**result.summary, **recorded}
    if args.json:
        print(dumps(s))
        return 0

    def num(value, scale=1.0, fmt=".1f"):
        return "n/a" if value is None else format(value * scale, fmt)

    print(f"status        {s['status']}")
    print(f"command       steering {s['steer_deg'][0]:g}/{s['steer_deg'][1]:g} deg, wheels "
          + "/".join(f"{r:g}" for r in s['wheel_rpm']) + " RPM, arc R = " + f"{radius:g} m")
    print(f"run           {s['sim_time_s']:.2f} s simulated in {s['steps']} steps of {s['dt_s'] * 1e3:g} ms, "
          f"completed {'yes' if s['completed'] else 'no'} (swept {s['swept_angle_deg']:.1f} deg), "
          f"initial sinkage {s['initial_sinkage_m'] * 1e3:.2f} mm")
    print(f"tracking      eps_RMS {num(s['eps_rms_m'], 1e3)} mm = {num(s['eps_rms_rel'], 100, '.2f')} % of R, "
          f"path {s['distance_m']:.3f} m")
    print(f"energy        {num(s['e_dist_elec_J_per_m'])} J/m electrical, "
          f"{num(s['e_dist_mech_J_per_m'], 1.0, '.2f')} J/m mechanical")
    print(f"speed         {s['wall_time_s']:.2f} s wall ({1e6 * s['wall_time_s'] / max(1, s['steps']):.0f} us/step), "
          f"compile {s['compile_time_s']:.1f} s, whole command {time.perf_counter() - args.started_s:.1f} s")
    print(f"triangles     {s['evaluated_triangles_per_wheel_step']:.0f} of {s['triangles_per_wheel']} evaluated "
          f"per wheel and step ({s['quadrature']} rule)")
    if args.out:
        print(f"written       {Path(args.out)}/ (trajectory.parquet, summary.json, forces.png, trajectory.png)")
    return 0


#: A simulation that has run this long [s] shows a progress line on a terminal.
PROGRESS_AFTER_S = 3.0


class _RunProgress:
    """simulate's progress callback: one updating line on stderr when it is a terminal, once the
    run has taken PROGRESS_AFTER_S, ended by a newline when the run is over."""

    def __init__(self):
        self.stream = sys.stderr
        self.start = time.perf_counter()
        self.shown = False

    def __call__(self, sim_time_s, duration_s, done):
        elapsed = time.perf_counter() - self.start
        if not self.stream.isatty() or not (self.shown or (not done and elapsed >= PROGRESS_AFTER_S)):
            return
        self.shown = True
        self.stream.write(f"\rsimulate: {sim_time_s:6.1f} of {duration_s:g} s simulated "
                          f"({100 * sim_time_s / duration_s:3.0f} %), {elapsed:4.0f} s wall" + ("\n" if done else ""))
        self.stream.flush()


EXIT_NO_FEASIBLE = 3


def _selection_options(opts):
    from .optimize.select import OBJECTIVES

    if opts.get("objective", "elec") not in OBJECTIVES:  # checked before any run, not after
        raise InputError(f"unknown objective {opts['objective']!r} (choose from {', '.join(OBJECTIVES)})")
    budget = opts.get("refine_budget", 200)
    if budget <= 0:
        raise InputError(f"--refine-budget must be positive, got {budget}")
    return {"objective": opts.get("objective", "elec"), "allow_incomplete": bool(opts.get("allow_incomplete", False)),
            "figures": bool(opts.get("figures", True)), "refine_budget": budget if opts.get("refine") else 0}


def _report_selection(store, eps, choice, as_json, runs=None):
    from .optimize.outputs import previous_selection, summary_lines, write_selection

    record, refined, message = write_selection(store, eps, runs=runs, **choice)
    if as_json:
        print(dumps(record))
    else:
        print("\n".join(summary_lines(record, refined)))
        if record["run_id"] is None and previous_selection(store.dir) is not None:
            print(f"written       nothing: {store.dir}/ keeps its previous selection")
        else:
            print(f"written       {store.dir}/ (best.json, table.md, pareto.csv"
                  + (", scatter.png, parameters.png" if choice["figures"] else "")
                  + (", optimum/" if record["run_id"] is not None else "")
                  + (", refined.json" if refined else "") + ")")
    if message:
        print(f"sandsteer: {message}", file=sys.stderr)
        return EXIT_NO_FEASIBLE
    return 0


def _executor(opts):
    """The executor the options name (this machine's cores, or a Dask cluster)."""
    from .sweep.executors import open_executor

    # a Dask client's own log (reconnect attempts, cancelled keys) would bury the one line
    # sandsteer prints: quiet while the executor is open
    return open_executor(opts.get("workers"), opts.get("scheduler"), opts.get("cluster"), quiet_logs=True)




def _cmd_optimize(args):
    from .sweep import options as so
    from .sweep.config import SweepConfig
    from .sweep.run import run_sweep
    from .sweep.store import read_manifest, sweep_folder

    opts = so.options_from(args)
    manifest = None if args.fresh else read_manifest(args.out) if os.path.isdir(args.out) else None
    base = SweepConfig.from_manifest(manifest) if manifest else None
    config = so.sweep_config(opts, base)
    eps = so.selection_eps_m(opts, config)
    choice = _selection_options(opts)
    with sweep_folder(args.out, args.fresh):  # held by this process (the client) to the end
        with _executor(opts) as executor:
            store = run_sweep(config, args.out, fresh=args.fresh, executor=executor)
        if config.samples < 8000 and base is None:
            print(f"sandsteer: {config.samples} Sobol samples (the study used 8,000)", file=sys.stderr)
        _say_how_many(store, config, base)
        _warn_if_pruned_tighter(config, eps)
        return _report_selection(store, eps, choice, args.json, config.samples)


def _say_how_many(store, config, base, where="sandsteer"):
    """One stderr line where the runs asked for are not the whole design the folder had."""
    from .optimize.outputs import runs_note

    note = runs_note(store, config, base)
    if note:
        print(f"{where}: {note}", file=sys.stderr)


def _cmd_select(args):
    from .sweep import options as so
    from .sweep.config import SweepConfig
    from .sweep.store import SweepStore, folder_lock

    opts = so.options_from(args)
    store = SweepStore.open(args.dir)
    with folder_lock(args.dir):
        if not store.parts():
            raise InputError(f"{args.dir}: no run has finished yet (0 of {store.manifest['runs']}); "
                             f"sandsteer optimize --out {args.dir} resumes the sweep")
        config = SweepConfig.from_manifest(store.manifest)
        eps = so.selection_eps_m(opts, config)
        _warn_if_pruned_tighter(config, eps)
        return _report_selection(store, eps, _selection_options(opts), args.json)


def _warn_if_pruned_tighter(config, eps):
    if config.prune_eps_m and eps > config.prune_eps_m * (1 + 1e-12):
        print(f"sandsteer: warning: runs were pruned at eps_acc {1e3 * config.prune_eps_m:.1f} mm; at "
              f"{1e3 * eps:.1f} mm some pruned runs might have been feasible", file=sys.stderr)


def _cmd_compare(args):
    from .optimize.compare import DEFAULT_RADII_M, compare_strategies, plan_comparison
    from .sweep import options as so
    from .sweep.executors import check_workers

    opts = so.options_from(args)
    radii = args.radii or opts.get("radii") or list(DEFAULT_RADII_M)
    choice = _selection_options(opts)
    check_workers(opts.get("workers"))  # a bad count is refused before any folder is read
    sweeps = plan_comparison(args.out, radii, opts)  # every configuration checked before any run starts
    executor_options = {"workers": opts.get("workers"), "scheduler": opts.get("scheduler"),
                        "cluster": opts.get("cluster"), "quiet_logs": True}
    comparison = compare_strategies(sweeps, args.out, executor_options=executor_options, **choice)
    if args.json:
        print(dumps({"rows": comparison.rows, "objective": comparison.objective}))
    else:
        print(comparison.markdown)
        print(f"written       {comparison.out_dir}/ ({', '.join(comparison.files)}, one sweep folder per radius "
              "and strategy)")
    if not comparison.any_feasible:
        print("sandsteer: no feasible run for any strategy at any radius: nothing to compare", file=sys.stderr)
        return EXIT_NO_FEASIBLE
    return 0


COMMANDS = {"force": _cmd_force, "wheel": _cmd_wheel, "sinkage": _cmd_sinkage, "simulate": _cmd_simulate,
            "optimize": _cmd_optimize, "select": _cmd_select, "compare": _cmd_compare}


def _cmd_experiments(args):
    from .experiments.cli import cmd_calibrate, cmd_evaluate

    return (cmd_evaluate if args.command == "evaluate" else cmd_calibrate)(args)


COMMANDS.update(evaluate=_cmd_experiments, calibrate=_cmd_experiments)


def _cmd_report(args):
    from .report.sources import check_folders

    check_folders(args.dirs)  # before the figures' libraries are imported
    from .report.page import build_report

    record = build_report(args.dirs, args.out)
    for note in record["notes"]:
        print(f"note          {note}")
    print(f"written       {Path(args.out)}/ (index.html, {len(record['tables'])} tables in tables/ as CSV and Markdown, "
          f"{len(record['figures'])} figures in figures/ as PNG and SVG, report.json)")
    return 0


COMMANDS["report"] = _cmd_report


def main(argv=None):
    """Entry point of the ``sandsteer`` console script; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    # SIGTERM ends a command as Ctrl-C does: stored results stay, workers are stopped
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        code = _main(argv)
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        # whoever read stdout has gone (sandsteer ... | head): stop quietly, as shell tools do;
        # stdout goes to /dev/null so that the interpreter's last flush cannot fail again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except OSError as exc:
        if exc.errno not in _CANNOT_WRITE:
            raise
        print(f"sandsteer: error: {_cannot_write(exc)}", file=sys.stderr)
        try:
            sys.stdout.flush()
        except OSError:  # stdout itself is on the full disk: its last flush must not fail again
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_CANNOT_WRITE
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


EXIT_CANNOT_WRITE = 1
#: Errors of a file system that refuses a write, each ending a command in one line: what every
#: command writes is written complete or not at all (files.atomic_write), so nothing is lost.
_CANNOT_WRITE = {errno.ENOSPC: "no space left on the device", errno.EDQUOT: "disk quota exceeded",
                 errno.EROFS: "read-only file system", errno.EACCES: "permission denied",
                 errno.EPERM: "permission denied"}


def _cannot_write(exc):
    """The one line for an OSError of :data:`_CANNOT_WRITE`: the file, and for a full disk or
    quota how much space is left where it was to go."""
    reason = _CANNOT_WRITE[exc.errno]
    if exc.filename is None:
        return f"{reason} (writing the output)"
    if exc.errno in (errno.EROFS, errno.EACCES, errno.EPERM):
        return f"{exc.filename}: {reason}"
    import shutil

    folder = Path(os.path.abspath(exc.filename)).parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    try:
        free = shutil.disk_usage(folder).free
        size, unit = next((s, u) for s, u in ((1e9, "GB"), (1e6, "MB"), (1e3, "kB"), (1, "bytes")) if free >= s or s == 1)
        free = f"{free / size:.3g} {unit} free there"
    except OSError:
        free = "free space unknown"
    return f"{reason} to write {exc.filename} ({free}); make room and run the command again"


def _main(argv):
    started = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # one line or nothing: library warnings stay off the terminal
            args = _parser().parse_args(argv)
            args.started_s = started  # for commands that report their whole time
            return COMMANDS[args.command](args)
    except _Exit as exc:
        return exc.status
    except _UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except InputError as exc:
        print(f"sandsteer: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("sandsteer: interrupted", file=sys.stderr)
        return 130
    except SweepError as exc:
        print(f"sandsteer: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
