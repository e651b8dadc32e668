"""``sandsteer force``, ``wheel`` and ``sinkage``: one wheel in the sand (SPEC §3, §4).

The wheel comes from ``--wheel``/``--type`` (a generator of :data:`WHEEL_TYPES`, tuned with
``--set``) or a mesh file; the medium from ``--medium`` with the flag overrides. The records
check the values (``force.WheelState`` the wheel state, ``terrain.media.Medium`` the scale);
a value out of their range is said here as the flag that gave it (:data:`STATE_FLAGS`).
"""

import dataclasses
import math

from ..errors import InputError
from ..jsonout import dumps
from ..units import MM_PER_M, RAD_S_PER_RPM, m_to_mm, mm_to_m, rpm_to_rad_s
from .flags import (add_json_flag, add_medium_flags, add_wheel_flags, finite, non_negative,
                    positive, said_as_flags)

#: The fields of a wheel state (force.WheelState and its constructors) as the flags of force and
#: sinkage give them: field -> (flag, factor from the field's unit to the flag's, the flag's unit).
STATE_FLAGS = {
    "sinkage_m": ("--sinkage-mm", MM_PER_M, "mm"),
    "rpm": ("--rpm", 1.0, "RPM"),
    "spin_rate_rad_s": ("--rpm", 1.0 / RAD_S_PER_RPM, "RPM"),
    "slip": ("--slip", 1.0, ""),
}
#: The velocity-mode flags of force (in rolling mode the velocity follows from --rpm and --slip).
VELOCITY_FLAGS = {f"velocity_m_s {axis}": (f"--v{axis}-mm-s", MM_PER_M, "mm/s") for axis in "xyz"}
#: The media scale of terrain.media.Medium (zeta or xi_n, by model) as --scale gives it.
SCALE_FLAGS = {field: ("--scale", 1.0, "N/m^3") for field in ("zeta_N_per_m3", "xi_n_N_per_m3")}

#: The generators of sandsteer.geometry.wheels.WHEEL_TYPES (the same names, kept here so that
#: parsing the flags imports no NumPy; tests/unit/test_cli.py checks that they agree).
WHEEL_TYPE_NAMES = ("smooth", "spiral", "grouser")


def add_parsers(sub):
    """The force, wheel and sinkage commands; returns their table entries."""
    force = sub.add_parser("force", allow_abbrev=False, help="force and moment of the sand on a wheel in one state")
    add_wheel_flags(force)
    add_medium_flags(force)
    force.add_argument("--sinkage-mm", type=non_negative, default=8.0,
                       help="depth of the wheel's lowest point below the surface (default 8)")
    force.add_argument("--spin-deg", type=finite, default=0.0, help="spin angle phi (default 0)")
    force.add_argument("--rpm", type=finite, default=6.0, help="spin rate, positive rolls forward (default 6)")
    force.add_argument("--slip", type=finite, default=None,
                       help="longitudinal slip s = 1 - v_x/(omega R) (default 0.2)")
    for axis in "xyz":
        force.add_argument(f"--v{axis}-mm-s", type=finite, default=None,
                           help=f"wheel-centre velocity {axis} [mm/s] (velocity mode)")
    add_json_flag(force)

    wheel = sub.add_parser("wheel", allow_abbrev=False,
                           help="generate or load a wheel, report it, check its resolution, export it")
    wheel.add_argument("--type", choices=WHEEL_TYPE_NAMES, default=None, help="built-in wheel (default spiral)")
    add_wheel_flags(wheel)
    wheel.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                       help="generator parameter, e.g. --set lugs=8 --set twist_deg=20 (repeatable)")
    wheel.add_argument("--export", metavar="FILE.stl", help="write the mesh as STL [m]")
    wheel.add_argument("--refine", type=positive, metavar="K",
                       help="the same built-in wheel with about K times the triangles (every resolution "
                            "parameter scaled together), e.g. a reference mesh for a convergence check")
    wheel.add_argument("--no-check", action="store_true", help="skip the resolution check")
    wheel.add_argument("--allow-large-mesh", action="store_true",
                       help="build meshes above 2,000,000 triangles (the resolution check builds 4x the wheel's)")
    add_json_flag(wheel)

    sinkage = sub.add_parser("sinkage", allow_abbrev=False, help="static sinkage of a wheel under a vertical load")
    add_wheel_flags(sinkage)
    add_medium_flags(sinkage)
    sinkage.add_argument("--load-n", type=positive, default=7.36,
                         help="vertical load on the wheel [N] (default 7.36: a quarter of 3 kg)")
    sinkage.add_argument("--rpm", type=finite, default=0.0, help="spin rate (default 0: pressing straight down)")
    sinkage.add_argument("--slip", type=finite, default=0.2, help="slip when spinning (default 0.2)")
    sinkage.add_argument("--spin-deg", type=finite, default=0.0, help="spin angle phi (default 0)")
    add_json_flag(sinkage)
    return {"force": cmd_force, "wheel": cmd_wheel, "sinkage": cmd_sinkage}


# --- flags into library objects (shared with simulate) -----------------------------------------


def generator(name, settings=()):
    """The built-in wheel ``name`` with the ``--set FIELD=VALUE`` items applied (the generator's
    own constructor checks the values)."""
    from ..geometry.wheels import WHEEL_TYPES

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
    from ..geometry.io import load_mesh

    name = getattr(args, "type", None) or args.wheel
    if name in WHEEL_TYPE_NAMES:
        wheel = generator(name, settings)
        return wheel.mesh(getattr(args, "allow_large_mesh", False)), wheel
    if settings:
        raise InputError("--set applies to built-in wheels only")
    return load_mesh(name, args.mesh_units, args.axle, args.centre_mm), None


def _medium(args):
    """The medium of --medium with --scale and --leading-ramp-deg applied (the model name is
    checked where the wrench is evaluated, terrain.media.model_id)."""
    from ..terrain.media import load_medium

    medium = load_medium(args.medium)
    if args.scale is not None:
        with said_as_flags(SCALE_FLAGS):
            medium = medium.with_scale(args.model, args.scale)
    if args.leading_ramp_deg is not None:
        medium = medium.with_overrides(leading_ramp_deg=args.leading_ramp_deg)
    return medium


def _vec(values, digits=6):
    """A vector for people: components below 1e-9 of the largest are round-off (the mirror
    symmetry of a wheel cancels to about 1e-17 of it) and are shown as 0."""
    floor = 1e-9 * max((abs(v) for v in values), default=0.0)
    return "(" + ", ".join(f"{(v if abs(v) >= floor else 0.0):+.{digits}g}" for v in values) + ")"


# --- commands ------------------------------------------------------------------------------------


def cmd_force(args):
    from ..force import PreparedWheel, WheelState, evaluate_wrench

    velocity_given = any(getattr(args, f"v{a}_mm_s") is not None for a in "xyz")
    if velocity_given and args.slip is not None:
        raise InputError("--slip cannot be combined with --vx-mm-s/--vy-mm-s/--vz-mm-s (choose slip or velocity)")
    medium = _medium(args)
    mesh, _ = _mesh(args)
    wheel = PreparedWheel.from_mesh(mesh)
    spin = math.radians(args.spin_deg)
    sinkage_m = mm_to_m(args.sinkage_mm)
    if velocity_given:
        velocity = tuple(mm_to_m(getattr(args, f"v{a}_mm_s") or 0.0) for a in "xyz")
        with said_as_flags({**STATE_FLAGS, **VELOCITY_FLAGS}):
            state = WheelState.from_sinkage(wheel, sinkage_m, spin, rpm_to_rad_s(args.rpm), velocity)
        slip = None
    else:
        slip = 0.2 if args.slip is None else args.slip
        with said_as_flags(STATE_FLAGS):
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
        "velocity_mm_s": [m_to_mm(v) for v in state.velocity_m_s],
        "centre_height_mm": m_to_mm(state.centre_z_m),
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


def cmd_wheel(args):
    from ..geometry.io import export_stl
    from ..resolution import check_resolution
    from ..terrain.media import PRESETS

    if (args.type or args.wheel) in WHEEL_TYPE_NAMES and not args.allow_large_mesh:
        from ..geometry.wheels import check_triangles, refined_by_triangles
        from ..limits import MAX_TRIANGLES

        built = generator(args.type or args.wheel, args.set)
        if args.refine is not None:  # the wheel that is built is the refined one
            built = refined_by_triangles(built, args.refine)
        check_triangles(built)  # refused before anything is built or exported
        fine = built.refined().triangle_count()
        if not args.no_check and fine > MAX_TRIANGLES:
            raise InputError(f"the resolution check builds the wheel with 4x its triangles ({fine:,}), more than the "
                             f"{MAX_TRIANGLES:,} sandsteer builds: --no-check skips it, --allow-large-mesh builds it")
    mesh, built = _mesh(args, args.set)
    if args.refine is not None:
        from ..geometry.wheels import refined_by_triangles

        if built is None:
            raise InputError("--refine applies to built-in wheels only (a mesh file cannot be refined)")
        built = refined_by_triangles(built, args.refine)
        mesh = built.mesh(args.allow_large_mesh)
    if args.export:
        export_stl(mesh, args.export)
    result = {
        "wheel": mesh.name,
        "parameters": dataclasses.asdict(built) if built else None,
        "triangles": mesh.triangle_count,
        "surface_area_m2": mesh.surface_area_m2,
        "volume_m3": mesh.volume_m3,
        "outer_radius_m": mesh.outer_radius_m,
        "width_m": mesh.width_m,
        "exported": args.export,
        "resolution_check": None,
    }
    if built is not None and not args.no_check:
        (check,) = check_resolution(built, PRESETS["quartz_sand"], allow_large_mesh=args.allow_large_mesh)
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
    if built is not None:
        print("parameters    " + ", ".join(f"{k}={v}" for k, v in dataclasses.asdict(built).items()))
    print(f"triangles     {mesh.triangle_count}")
    print(f"surface area  {mesh.surface_area_m2 * 1e4:.2f} cm^2   volume {mesh.volume_m3 * 1e6:.2f} cm^3")
    print(f"outer radius  {mesh.outer_radius_m * 1e3:.2f} mm   width {mesh.width_m * 1e3:.2f} mm")
    check = result["resolution_check"]
    if check is None:
        why = "skipped (--no-check)" if built is not None else "not available for a mesh file (it cannot be refined)"
        print(f"resolution    {why}")
    else:
        verdict = "converged" if check["converged"] else "NOT converged"
        print(f"resolution    against 4x triangles ({check['refined_triangles']}) at 8 mm sinkage, 6 RPM, slip 0.2, "
              f"lug-pitch average: F_z {100 * check['change_force_z']:+.2f} %, "
              f"M_y {100 * check['change_moment_y']:+.2f} % -> {verdict} (limit 1 %)")
    if args.export:
        print(f"exported      {args.export} (STL, metres)")
    return 0


def cmd_sinkage(args):
    from ..force import PreparedWheel, static_sinkage

    medium = _medium(args)
    mesh, _ = _mesh(args)
    wheel = PreparedWheel.from_mesh(mesh)
    with said_as_flags(STATE_FLAGS):
        sinkage = static_sinkage(wheel, args.load_n, medium, args.model, args.rpm, args.slip,
                                 math.radians(args.spin_deg), dynamic=not args.no_dynamic, quadrature=args.quadrature)
    result = {"sinkage_mm": m_to_mm(sinkage), "load_N": args.load_n, "model": args.model, "medium": medium.name,
              "rpm": args.rpm, "triangles": mesh.triangle_count}
    if args.json:
        print(dumps(result))
    else:
        motion = "pressing straight down" if args.rpm == 0 else f"{args.rpm:g} RPM at slip {args.slip:g}"
        print(f"static sinkage {m_to_mm(sinkage):.3f} mm under {args.load_n:g} N ({mesh.name}, {args.model}, "
              f"{medium.name}, {motion})")
    return 0
