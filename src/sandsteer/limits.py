"""The ranges and caps on what users give sandsteer, in one place (README lists them where
each applies: Commands, Simulating the rover, Optimising, Experiments).

Each range keeps a result finite and a run meaningful; each cap keeps a typo from eating the
machine (a 0.01 mm mesh segment asked for 150 million triangles and grew to 3.7 GB before it
was killed; a 200 MB TOML file took two minutes to parse). The checks that use them live with
the records they guard (``Command.check``, ``ArcTask``, ``force.WheelState``,
``terrain.media.Medium``, the wheel generators, the readers).
"""

import os

from .errors import InputError

#: Largest wheel speed [RPM] of a command: 100 times the study's 6 RPM, 3.8 m/s at the rim of
#: its 0.06 m wheel (the default motor runs free at about 33 RPM).
MAX_WHEEL_RPM = 600.0
#: Largest steering angle [deg], even with --allow-out-of-range: beyond it the wheel faces backwards.
MAX_STEER_DEG = 90.0
#: Arc radii [m]: a 0.3 m rover cannot follow a tighter arc, and to the metrics a wider one is a
#: straight line (the study drove 0.45-0.9 m).
RADIUS_RANGE_M = (0.05, 20.0)
#: Longest simulated run [s] (T_max, given or default): 1.8 million steps of 2 ms; the study's
#: default T_max is 50 s (a --duration of 1e12 s asked for 22 PiB of trajectory).
MAX_DURATION_S = 3600.0
#: Largest wheel-centre speed component [m/s] of a wheel state (``force.WheelState``; the
#: velocity mode of ``sandsteer force``).
MAX_SPEED_M_S = 10.0
#: Longitudinal slip s = 1 - v_x / (omega R) of a rolling wheel state (``WheelState.rolling``:
#: ``force`` and ``sinkage``): from a wheel pushed at twice its rim speed (-1) to one spinning
#: in place (1).
SLIP_RANGE = (-1.0, 1.0)
#: Largest media scale [N/m^3] of a medium (zeta, xi_n; a file or --scale): 1,000 N/cm^3, 300
#: times the stiffest preset.
MAX_SCALE_N_PER_M3 = 1e9
#: Largest wheel mesh a generator builds without --allow-large-mesh (the default spiral has
#: 12,648 triangles; the resolution check builds four times the wheel's count).
MAX_TRIANGLES = 2_000_000

_MIB = 1 << 20
#: Largest input file [bytes] by kind: TOML files (rover, medium, sweep, trials: a rover is
#: 2 kB), mesh files (a binary STL of 5 million triangles), trial logs (a 1 kHz current log of
#: about 90 minutes; a trial lasts a minute).
FILE_SIZE_LIMITS = {"toml": 2 * _MIB, "mesh": 256 * _MIB, "log": 64 * _MIB}


def check_file_size(path, kind, label):
    """Refuse ``path`` when it is larger than ``FILE_SIZE_LIMITS[kind]``, before it is read;
    ``label`` starts the message ('mesh file', 'rover file'). A missing or unreadable file
    is left to its reader to report."""
    try:
        size = os.stat(path).st_size
    except (OSError, ValueError):
        return
    limit = FILE_SIZE_LIMITS[kind]
    if size > limit:
        raise InputError(f"{label} {path}: {size / _MIB:.1f} MiB, larger than the {limit / _MIB:g} MiB "
                         f"sandsteer reads for a {kind} file")
