"""A sweep described by one TOML file plus flags (``--config``), resolved into a SweepConfig.

Precedence, highest first: flags, the ``--config`` file, the manifest of the sweep being
resumed, the built-in defaults. Keys of the file are the long option names with underscores
(``radius``, ``samples``, ``eps_acc_rel``, ``ref_rpm``, ...); ``[ranges]`` gives
``name = [lower, upper]`` per parameter (and per swept [controller] gain, ``gain_NAME``, with
``controller = "arc"``); ``dynamic = false`` is ``--no-dynamic``.
"""

import dataclasses
import math
from pathlib import Path

from ..config import read_toml
from ..errors import InputError
from ..integration import DEFAULT_INTEGRATION, Integration, integration_with
from .config import SweepConfig
from .space import GAIN_PREFIX, PARAMETERS, ParameterSpace, check_gain_name

_NUMBER = (int, float)
#: Keys a sweep file may hold, with the types they take.
KEYS = {
    "radius": _NUMBER, "radii": list, "strategy": str, "samples": int, "seed": int, "prune": bool, "workers": int,
    "rover": str, "wheel": str, "mesh_units": str, "axle": str, "centre_mm": list, "medium": str,
    "leading_ramp_deg": _NUMBER, "quadrature": str, "model": str,
    "duration": _NUMBER, "dt": _NUMBER, "study_step": bool, "raw_contact": bool, "integrator": str, "jacobian_every": int, "jacobian_mesh": str, "controller": str, "ref_rpm": _NUMBER, "dynamic": bool, "allow_out_of_range": bool,
    "eps_acc": _NUMBER, "eps_acc_rel": _NUMBER, "objective": str, "allow_incomplete": bool, "refine": bool,
    "refine_budget": int, "figures": bool, "ranges": dict, "scheduler": str, "cluster": str,
}
DEFAULT_EPS_ACC_REL = 0.05
DEFAULT_SAMPLES = 8000


def read_sweep_file(path):
    """The options in a sweep TOML file, checked: known keys, the right types."""
    data = read_toml(path, "sweep file")
    for key, value in data.items():
        if key not in KEYS:
            raise InputError(f"sweep file {path}: unknown key {key!r} (known: {', '.join(sorted(KEYS))})")
        kind = KEYS[key]
        ok = isinstance(value, kind) and not (isinstance(value, bool) and kind in (int, _NUMBER))
        if not ok:
            raise InputError(f"sweep file {path}: {key} has the wrong type ({type(value).__name__})")
    if "ranges" in data:
        data["ranges"] = _ranges(data["ranges"].items(), f"sweep file {path}: [ranges]")
    if "centre_mm" in data and (len(data["centre_mm"]) != 3 or not all(
            isinstance(v, _NUMBER) and not isinstance(v, bool) for v in data["centre_mm"])):
        raise InputError(f"sweep file {path}: centre_mm needs three numbers [x, y, z]")
    # files named in the sweep file are relative to it
    from ..geometry.wheels import WHEEL_TYPES
    from ..terrain.media import PRESETS

    here = Path(path).parent
    if "rover" in data:
        data["rover"] = str(here / data["rover"])
    if "wheel" in data and data["wheel"] not in WHEEL_TYPES:
        data["wheel"] = str(here / data["wheel"])
    if "medium" in data and data["medium"] not in PRESETS:
        data["medium"] = str(here / data["medium"])
    return data


def _ranges(items, where):
    out = {}
    for name, value in items:
        if name.startswith(GAIN_PREFIX):
            check_gain_name(name, where)
        elif name not in PARAMETERS:
            raise InputError(f"{where}: unknown parameter {name!r} (choose from {', '.join(PARAMETERS)}, "
                             f"or gain_NAME for a [controller] gain)")
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise InputError(f"{where}: {name} needs [lower, upper]")
        try:
            lo, hi = float(value[0]), float(value[1])
        except (TypeError, ValueError):
            raise InputError(f"{where}: {name} needs two numbers") from None
        out[name] = (lo, hi)
    return out


def options_from(args):
    """Flags given on the command line (argparse namespace, unset flags None) merged over the
    ``--config`` file's options."""
    opts = read_sweep_file(args.config) if getattr(args, "config", None) else {}
    flags = {k: v for k, v in vars(args).items() if v is not None and k not in ("config", "command", "json", "dir")}
    if "range" in flags:
        flags["ranges"] = {**opts.get("ranges", {}), **_ranges(((n, (lo, hi)) for n, lo, hi in flags.pop("range")),
                                                               "--range")}
    if flags.pop("no_dynamic", None):
        flags["dynamic"] = False
    if flags.pop("no_figures", None):
        flags["figures"] = False
    if "eps_acc" in flags or "eps_acc_rel" in flags:  # a threshold flag replaces the file's, in either form
        opts.pop("eps_acc", None)
        opts.pop("eps_acc_rel", None)
    opts.update(flags)
    if "eps_acc" in opts and "eps_acc_rel" in opts:
        raise InputError("give eps_acc as --eps-acc (m) or --eps-acc-rel (fraction of R), not both")
    return opts


def eps_acc_m(opts, radius_m):
    """The accuracy threshold [m]: --eps-acc, or --eps-acc-rel (default 0.05) times R."""
    if "eps_acc" in opts:
        value = float(opts["eps_acc"])
    else:
        value = float(opts.get("eps_acc_rel", DEFAULT_EPS_ACC_REL)) * radius_m
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"eps_acc must be positive, got {value:g}")
    # 12 significant digits: 0.05 x 0.45 m is 0.0225 m, whichever way it was written
    return float(f"{value:.12g}")


def sweep_config(opts, base=None, radius_m=None, strategy=None):
    """The SweepConfig of ``opts`` over ``base`` (a resumed sweep's config, or None: defaults).
    ``radius_m`` and ``strategy`` override (used by compare)."""
    from ..rover.spec import RoverSpec, load_rover
    from ..terrain.media import load_medium

    radius = radius_m if radius_m is not None else opts.get("radius", base.radius_m if base else None)
    if radius is None:
        raise InputError("--radius is required for a new sweep")
    values = {"radius_m": float(radius)}
    if base is None:
        base_space = ParameterSpace()
        rover = load_rover(opts["rover"]) if "rover" in opts else RoverSpec()
    else:
        base_space = base.space
        rover = load_rover(opts["rover"]) if "rover" in opts else base.rover
    if "wheel" in opts:
        rover = dataclasses.replace(rover, wheel=_wheel(opts))
    values["rover"] = rover
    strategy = strategy or opts.get("strategy", base_space.strategy)
    ranges = dict(base_space.ranges)
    if strategy != base_space.strategy and base is not None and strategy == "fs":
        from .space import TABLE_I

        ranges.update({k: TABLE_I[k] for k in ("steer_fl_deg", "steer_fr_deg")})
    given = opts.get("ranges", {})
    ranges.update({k: v for k, v in given.items() if not k.startswith(GAIN_PREFIX)})
    gains = dict(base_space.gains)  # a resumed sweep keeps the gains it swept, as it keeps its ranges
    gains.update({k[len(GAIN_PREFIX):]: v for k, v in given.items() if k.startswith(GAIN_PREFIX)})
    allow = opts.get("allow_out_of_range", base_space.allow_out_of_range)
    values["space"] = ParameterSpace(strategy, ranges, bool(allow), gains)
    if "medium" in opts:
        values["medium"] = load_medium(opts["medium"])
    if "leading_ramp_deg" in opts:
        # recorded in the manifest through the medium's TOML, like every other medium number
        medium = values.get("medium") or (base.medium if base else SweepConfig.medium)
        values["medium"] = medium.with_overrides(leading_ramp_deg=float(opts["leading_ramp_deg"]))
    for key, field in (("samples", "samples"), ("seed", "seed"), ("model", "model"),
                       ("duration", "duration_s"), ("ref_rpm", "ref_rpm"), ("dynamic", "dynamic"),
                       ("quadrature", "quadrature"), ("controller", "controller")):
        if key in opts:
            values[field] = opts[key]
    integration = integration_with(
        Integration(base.dt_s, base.contact_filter_s, base.integrator, base.jacobian_every, base.jacobian_mesh)
        if base else DEFAULT_INTEGRATION,
        opts.get("study_step"), opts.get("dt"), opts.get("raw_contact"), opts.get("integrator"),
        opts.get("jacobian_every"), opts.get("jacobian_mesh"))
    values.update(dt_s=integration.dt_s, contact_filter_s=integration.contact_filter_s,
                  integrator=integration.integrator, jacobian_every=integration.jacobian_every,
                  jacobian_mesh=integration.jacobian_mesh)
    for key in ("dt_s", "duration_s", "ref_rpm"):
        if key in values:
            values[key] = float(values[key])
    if base is None:
        values.setdefault("samples", DEFAULT_SAMPLES)
        config = SweepConfig(**values)
    else:
        config = dataclasses.replace(base, **values)
    if opts.get("prune"):
        given = "eps_acc" in opts or "eps_acc_rel" in opts
        if given or base is None or not base.prune_eps_m:
            config = dataclasses.replace(config, prune_eps_m=eps_acc_m(opts, config.radius_m))
    if strategy == "ds" and any(k in opts.get("ranges", {}) for k in ("steer_fl_deg", "steer_fr_deg")):
        raise InputError("--strategy ds fixes both steering angles at zero: leave out their ranges")
    return config


def selection_eps_m(opts, config):
    """The selection threshold [m]: as given, else the one a pruned sweep was pruned at (a
    looser one would miss pruned runs), else 0.05 R."""
    if "eps_acc" not in opts and "eps_acc_rel" not in opts and config.prune_eps_m:
        return config.prune_eps_m
    return eps_acc_m(opts, config.radius_m)


def _wheel(opts):
    from ..geometry.io import FileWheel
    from ..geometry.wheels import WHEEL_TYPES

    name = opts["wheel"]
    if name in WHEEL_TYPES:
        return WHEEL_TYPES[name]()
    centre = opts.get("centre_mm")
    wheel = FileWheel(str(Path(name).resolve()), opts.get("mesh_units", "m"), opts.get("axle", "y"),
                      tuple(centre) if centre else None)
    wheel.mesh()  # a bad file is refused here, before anything runs
    return wheel
