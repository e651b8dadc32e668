"""The command line's building blocks: the argparse parser that raises instead of exiting, the
number types of the flags (checked by :mod:`sandsteer.validate`), and the flag groups several
commands share, each declared once here.

Light on purpose: ``sandsteer --help`` imports this and the command modules, never NumPy,
Numba, pandas, Dask or Matplotlib.
"""

import argparse
import contextlib
import sys

from ..errors import InputError
from ..validate import OutOfRange, number_from_text

#: Wheels a flag may name (the generators of sandsteer.geometry.wheels.WHEEL_TYPES, which the
#: help text lists without importing NumPy); anything else is a mesh file.
WHEEL_CHOICES = "smooth|spiral|grouser|PATH"
#: sandsteer.force.DEFAULT_QUADRATURE, kept here so that parsing imports no NumPy
#: (tests/unit/test_cli.py checks that they agree).
DEFAULT_QUADRATURE = "clipped"


class UsageError(Exception):
    """A flag argparse refuses (unknown, missing, malformed): one line, exit 2."""


class Exit(Exception):
    """--help or --version has been answered: the command ends with this status."""

    def __init__(self, status):
        self.status = status


class Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage and exiting."""

    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")

    def exit(self, status=0, message=None):
        if message:
            sys.stderr.write(message)
        raise Exit(status)


def _number(rule):
    def parse(text):
        try:
            return number_from_text(text, rule)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = {None: "finite", "positive": "positive", "non-negative": "non_negative"}[rule]
    return parse


#: argparse types: a finite number, one > 0, one >= 0 (refused in one line naming the flag).
finite = _number(None)
positive = _number("positive")
non_negative = _number("non-negative")


@contextlib.contextmanager
def said_as_flags(flags):
    """Within the block, a value that a record refuses as out of its range
    (:class:`sandsteer.validate.OutOfRange`) is said as the flag that gave it: ``flags`` maps the
    record's field to (flag, factor from the field's unit to the flag's, the flag's unit). The
    range itself is the record's, checked there and only there."""
    try:
        yield
    except OutOfRange as exc:
        if exc.field not in flags:
            raise
        flag, factor, unit = flags[exc.field]
        raise InputError(exc.said_as(flag, factor, unit)) from None


def add_wheel_flags(p, default="spiral", help=None, file_defaults=True):
    """--wheel and the mesh-file flags (--mesh-units, --axle, --centre-mm). ``file_defaults``
    False leaves the file flags unset (None) for a sweep, whose config file or manifest fills them."""
    p.add_argument("--wheel", default=default, metavar=WHEEL_CHOICES,
                   help=help or "built-in wheel or a mesh file (STL, OBJ, PLY); default spiral")
    p.add_argument("--mesh-units", choices=("m", "mm"), default="m" if file_defaults else None,
                   help="length unit of a mesh file (default m)")
    p.add_argument("--axle", choices=("x", "y", "z"), default="y" if file_defaults else None,
                   help="axle axis of a mesh file (default y)")
    p.add_argument("--centre-mm", nargs=3, type=finite, metavar=("X", "Y", "Z"),
                   help="axle centre in file coordinates [mm]; default the bounding-box centre")


def add_medium_flags(p):
    """The whole medium group of ``force`` and ``sinkage``: model and medium, --scale,
    --no-dynamic, the ramp and the quadrature."""
    add_model_flags(p)
    p.add_argument("--scale", type=positive, metavar="N_PER_M3",
                   help="media scale [N/m^3]: zeta for drfm, xi_n for rft3d (overrides the medium)")
    add_no_dynamic_flag(p)
    add_ramp_flags(p)


def add_model_flags(p, defaults=True):
    """--model and --medium; ``defaults`` False leaves them unset (None) for a sweep, whose
    config file or manifest fills them."""
    p.add_argument("--model", default="drfm" if defaults else None, help="force model: drfm (default) or rft3d")
    p.add_argument("--medium", default="quartz_sand" if defaults else None, metavar="NAME|FILE.toml",
                   help="medium preset or TOML file" + ("" if defaults else " (default quartz_sand)"))


def add_no_dynamic_flag(p, defaults=True):
    """--no-dynamic; unset (None rather than False) for a sweep when ``defaults`` is False."""
    p.add_argument("--no-dynamic", action="store_true", default=False if defaults else None,
                   help="switch off the dynamic term (SPEC §4.3)")


def add_integrator_flags(p):
    """--dt, --study-step, --raw-contact, --integrator, --jacobian-every and --jacobian-mesh (SPEC §5 'Step
    size'), all unset (None) unless given, so that the default integration, or for a resumed
    sweep its manifest's, fills what is not (:func:`integration_from`)."""
    from ..integration import DEFAULT_INTEGRATION as d
    from ..integration import INTEGRATOR_NAMES, JACOBIAN_MESHES
    from ..integration import STUDY_INTEGRATION as s

    p.add_argument("--dt", type=positive, metavar="S",
                   help=f"time step [s] (default {d.dt_s:g}; {s.dt_s:g} with --study-step)")
    p.add_argument("--study-step", action="store_true", default=None,
                   help=f"the study's integration: semi-implicit Euler at {s.dt_s * 1e3:g} ms behind a "
                        f"{s.contact_filter_s * 1e3:g} ms low-pass on the sand wrench (default: linearly implicit "
                        f"Euler at {d.dt_s * 1e3:g} ms on the raw contact)")
    p.add_argument("--raw-contact", action="store_true", default=None,
                   help="no contact low-pass (the default integration has none; with --study-step it removes the "
                        "study's)")
    p.add_argument("--integrator", choices=INTEGRATOR_NAMES,
                   help=f"velocity update (default {d.integrator}; {s.integrator} with --study-step)")
    p.add_argument("--jacobian-every", type=int, metavar="N",
                   help=f"linearly-implicit: steps between refreshes of the sand's velocity sensitivity "
                        f"(default {d.jacobian_every})")
    p.add_argument("--jacobian-mesh", choices=JACOBIAN_MESHES,
                   help=f"linearly-implicit: the wheel mesh the sensitivity's probes evaluate: the run's own, or the "
                        f"built-in wheel at half its resolution each way (never below 2.5 mm and 10 slices) with the "
                        f"run's quadrature (coarse) or the centroid rule (coarse-centroid) (default {d.jacobian_mesh})")


def integration_from(args, base=None):
    """The :class:`~sandsteer.integration.Integration` the integration flags of ``args`` make
    of ``base`` (None: the default)."""
    from ..integration import DEFAULT_INTEGRATION, integration_with

    return integration_with(base or DEFAULT_INTEGRATION, args.study_step, args.dt, args.raw_contact,
                            args.integrator, args.jacobian_every, args.jacobian_mesh)


def add_ramp_flags(p, defaults=True):
    """--leading-ramp-deg and --quadrature (SPEC §4 step 3); --quadrature unset for a sweep
    when ``defaults`` is False."""
    p.add_argument("--leading-ramp-deg", type=non_negative, default=None, metavar="DEG",
                   help="theta_0 of the leading ramp, SPEC §4 step 3 [deg]; overrides the medium's "
                        "(0: the sharp rule of the published models)")
    p.add_argument("--quadrature", choices=("centroid", "clipped"), default=DEFAULT_QUADRATURE if defaults else None,
                   help="per-triangle rule, SPEC §4 step 3: clipped (default; each triangle cut at the surface and "
                        "at n.v = 0) or centroid (a triangle counts whole at its centroid, the reference rule; the "
                        "default before issue 12)")


def add_rover_flag(p):
    p.add_argument("--rover", metavar="FILE.toml", help="rover description (default: the study's robot)")


def add_json_flag(p, help="print JSON only"):
    p.add_argument("--json", action="store_true", help=help)


def add_controller_flag(p, defaults=True):
    """--controller none|arc (issue 16); unset (None) for a sweep when ``defaults`` is False."""
    p.add_argument("--controller", choices=("none", "arc"), default="none" if defaults else None,
                   help="none: open loop, the command as given (default); arc: feedback around it "
                        "(Stanley steering and yaw-rate feedback, the rover's [controller] gains)")


def add_plant_flags(p, scales=False):
    """--plant-scale and --plant-medium: the sand the rover drives on differs from the model's
    (issue 16 part 3). ``scales`` True takes several scales (``robustness``)."""
    if scales:
        p.add_argument("--plant-scale", nargs="+", type=positive, default=None, metavar="F",
                       help="plant media scales as multiples of the model's (default 0.7 1.0 1.3)")
    else:
        p.add_argument("--plant-scale", type=positive, default=1.0, metavar="F",
                       help="drive on sand whose media scale is F times the model's (default 1)")
    p.add_argument("--plant-medium", metavar="NAME|FILE.toml",
                   help="drive on this medium instead of --medium's (scaled by --plant-scale)")
