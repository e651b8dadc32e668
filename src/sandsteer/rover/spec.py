"""The rover: geometry, mass, wheels and motors (SPEC §1, §2), as one validated record.

The built-in default is the reference study's robot (SPEC §2). The study published mass,
chassis size, wheel size and steering range; it did not publish wheelbase, track, pivot
offset, CoM position or wheel-centre height, so those are estimates here (each marked), to be
overridden from a TOML file (units in the key names) when the real numbers are known.
"""

import json
import math
import sys
from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np

from ..config import read_toml
from ..errors import InputError
from ..geometry.io import FileWheel
from ..geometry.wheels import KEYS_ADDED, WHEEL_TYPES, SpiralWheel
from ..validate import check_number
from .controller import NOTES as CONTROLLER_NOTES
from .controller import ControllerSpec
from .motor import MotorSpec

#: Wheel order everywhere in sandsteer.
WHEEL_NAMES = ("fl", "fr", "rl", "rr")

ESTIMATES = {
    "wheelbase_m": "estimate: a 0.30 m chassis with 0.12 m wheels at its corners",
    "track_m": "estimate: wheel centre to wheel centre, the 0.20 m chassis plus half of each 0.06 m wheel",
    "pivot_offset_m": "estimate: the wheel centre sits a half wheel width outboard of its steering pivot",
    "com_x_m": "estimate: slightly rearward (the rear wheels carry more load, SPEC §2)",
    "com_height_above_axles_m": "estimate: battery and electronics low in a 0.15 m tall chassis",
    "wheel_mass_kg": "estimate: a 3D-printed 0.12 m wheel with hub",
}


@dataclass(frozen=True)
class RoverSpec:
    """A four-wheeled rover with independently steered front wheels on offset pivots.

    Geometry in the body frame (x forward, y left, z up, SPEC §1): the axles sit
    ``wheelbase_m`` apart, the wheel centres ``track_m`` apart laterally, all at
    ``com_height_above_axles_m`` below the CoM; the CoM lies ``com_x_m`` ahead of the midpoint
    between the axles (negative: rearward) and ``com_y_m`` to its left. Each front wheel centre
    sits ``pivot_offset_m`` outboard of its vertical steering pivot (SPEC §1: d_m).
    ``yaw_inertia_kg_m2`` None: the chassis box plus the wheels as point masses.
    """

    name: str = "study_rover"
    mass_kg: float = 3.0
    chassis_length_m: float = 0.30
    chassis_width_m: float = 0.20
    chassis_height_m: float = 0.15
    wheelbase_m: float = 0.22
    track_m: float = 0.26
    pivot_offset_m: float = 0.03
    com_x_m: float = -0.02
    com_y_m: float = 0.0
    com_height_above_axles_m: float = 0.02
    wheel_mass_kg: float = 0.15
    yaw_inertia_kg_m2: float | None = None
    steer_limit_deg: float = 15.0
    wheel: object = field(default_factory=SpiralWheel)
    motor: MotorSpec = field(default_factory=MotorSpec)
    controller: ControllerSpec = field(default_factory=ControllerSpec)

    def __post_init__(self):
        if not isinstance(self.name, str):
            raise InputError(f"rover: name must be text, got {self.name!r}")
        for name in ("mass_kg", "chassis_length_m", "chassis_width_m", "chassis_height_m", "wheelbase_m",
                     "track_m", "wheel_mass_kg", "steer_limit_deg"):
            check_number(f"rover: {name}", getattr(self, name), "positive")
        for name in ("pivot_offset_m", "com_height_above_axles_m"):
            check_number(f"rover: {name}", getattr(self, name), "non-negative")
        for name in ("com_x_m", "com_y_m"):
            check_number(f"rover: {name}", getattr(self, name))
        if self.yaw_inertia_kg_m2 is not None:
            check_number("rover: yaw_inertia_kg_m2", self.yaw_inertia_kg_m2, "positive")
        if not 4 * self.wheel_mass_kg < self.mass_kg:
            raise InputError("rover: four wheels cannot weigh as much as the whole rover (wheel_mass_kg)")
        if not self.pivot_offset_m < 0.5 * self.track_m:
            raise InputError("rover: pivot_offset_m must be less than half the track")
        if not (abs(self.com_x_m) < 0.5 * self.wheelbase_m and abs(self.com_y_m) < 0.5 * self.track_m):
            raise InputError("rover: the CoM must lie inside the wheel footprint (com_x_m, com_y_m)")

    # --- derived geometry ----------------------------------------------------------------

    @property
    def wheel_radius_m(self):
        """Outer radius of the wheels [m]."""
        return self.wheel.outer_radius_m

    def pivots_m(self):
        """(4, 3) steering pivots (front) and wheel centres (rear) relative to the CoM [m]."""
        half_wb, half_tr = 0.5 * self.wheelbase_m, 0.5 * self.track_m
        inner = half_tr - self.pivot_offset_m
        z = -self.com_height_above_axles_m
        pts = np.array([[half_wb, inner, z], [half_wb, -inner, z], [-half_wb, half_tr, z], [-half_wb, -half_tr, z]])
        return pts - [self.com_x_m, self.com_y_m, 0.0]

    def wheel_centres_m(self, steer_rad=(0.0, 0.0)):
        """(4, 3) wheel centres relative to the CoM for front steering angles [rad] (SPEC §1:
        r_i = p_pivot,i + R_z(delta_i) [0, +-d_m, 0], + for the left wheel)."""
        centres = self.pivots_m()
        for i, (delta, side) in enumerate(zip(steer_rad, (1.0, -1.0))):
            centres[i, 0] += -math.sin(delta) * side * self.pivot_offset_m
            centres[i, 1] += math.cos(delta) * side * self.pivot_offset_m
        return centres

    @property
    def yaw_inertia(self):
        """I_zz about the CoM [kg m^2]: given, or the chassis box (mass less the wheels, about
        its centre at the CoM) plus the four wheels as point masses at their centres."""
        if self.yaw_inertia_kg_m2 is not None:
            return float(self.yaw_inertia_kg_m2)
        chassis = self.mass_kg - 4 * self.wheel_mass_kg
        box = chassis * (self.chassis_length_m**2 + self.chassis_width_m**2) / 12.0
        c = self.wheel_centres_m()
        return float(box + self.wheel_mass_kg * np.sum(c[:, 0] ** 2 + c[:, 1] ** 2))

    # --- TOML ------------------------------------------------------------------------------

    def to_toml(self, controller=True, recorded=False):
        """The resolved rover as TOML (``sandsteer simulate --print-rover``). ``controller``
        False leaves out the [controller] table: a sweep's identity of an open-loop sweep, in
        which the gains decide nothing, keeps the text (and hash) it had before the table existed.
        ``recorded`` leaves out the wheel keys added since records were first made
        (:data:`~sandsteer.geometry.wheels.KEYS_ADDED`) where they hold the value every wheel had
        before, so that a sweep's identity keeps the text it had (``rover_from_dict(...,
        recorded=True)`` reads them back)."""
        lines = ["# sandsteer rover (SI units; names carry the unit)"]
        for f in fields(self):
            if f.name in ("wheel", "motor", "controller"):
                continue
            value = getattr(self, f.name)
            if value is None:
                lines.append(f"# {f.name} = (computed: {self.yaw_inertia:.6g})")
                continue
            note = f"  # {ESTIMATES[f.name]}" if f.name in ESTIMATES else ""
            lines.append(f"{f.name} = {_toml_value(value)}{note}")
        lines += ["", "[wheel]", f'type = "{self.wheel.kind}"']
        before = KEYS_ADDED.get(self.wheel.kind, {}) if recorded else {}
        lines += [f"{k} = {_toml_value(v)}" for k, v in asdict(self.wheel).items()
                  if v is not None and not (k in before and v == before[k])]
        lines += ["", "[motor]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in self.motor.to_dict().items()]
        if controller:
            lines += ["", "[controller]  # used with --controller arc (issue 16)"]
            lines += [f"{k} = {_toml_value(v)}  # {CONTROLLER_NOTES[k]}" for k, v in self.controller.to_dict().items()]
        return "\n".join(lines) + "\n"


def _toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a valid TOML basic string (escapes included)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(float(value))


def rover_from_dict(data, where="rover", recorded=False):
    """A rover from a mapping as read from TOML: top-level fields, a [wheel] table (``type``
    and generator fields) and a [motor] table. ``recorded``: the TOML a record wrote (a sweep's
    manifest, a run's summary), whose [wheel] table may predate keys added since; those take
    the values every wheel had before (:data:`~sandsteer.geometry.wheels.KEYS_ADDED`), not
    today's defaults."""
    data = dict(data)
    names = {f.name for f in fields(RoverSpec)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise InputError(f"{where}: unknown key(s) {', '.join(unknown)}")
    base = RoverSpec()
    if "wheel" in data:
        table = dict(data["wheel"]) if isinstance(data["wheel"], dict) else None
        if table is None:
            raise InputError(f"{where}: [wheel] must be a table")
        kind = table.pop("type", "spiral")
        if recorded and isinstance(kind, str):
            table = {**KEYS_ADDED.get(kind, {}), **table}
        kinds = {**WHEEL_TYPES, "file": FileWheel}
        if not isinstance(kind, str) or kind not in kinds:
            raise InputError(f"{where}: unknown wheel type {kind!r} (choose {', '.join(kinds)})")
        cls = kinds[kind]
        allowed = {f.name for f in fields(cls)}
        bad = sorted(set(table) - allowed)
        if bad:
            raise InputError(f"{where}: [wheel] unknown key(s) {', '.join(bad)}")
        try:
            data["wheel"] = cls(**table)
        except (TypeError, InputError) as exc:
            raise InputError(f"{where}: [wheel] {exc}") from None
    if "motor" in data:
        if not isinstance(data["motor"], dict):
            raise InputError(f"{where}: [motor] must be a table")
        data["motor"] = MotorSpec.from_dict(data["motor"], where=f"{where} [motor]")
    if "controller" in data:
        data["controller"] = ControllerSpec.from_dict(data["controller"], where=f"{where} [controller]")
    try:
        return replace(base, **data)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def defaulted_keys(data):
    """The keys a rover mapping (as read from TOML) leaves out, which come from the default
    rover: top-level fields, ``wheel`` and ``motor`` when their tables are missing, and
    ``motor.KEY`` for a [motor] table's missing keys. Not listed: ``yaw_inertia_kg_m2``,
    computed when absent, a motor's ``source``, the fields of a given [wheel] table (the
    wheel type's own defaults), and the [controller] table (gains only closed loop uses)."""
    missing = [f.name for f in fields(RoverSpec) if f.name not in data and f.name not in ("yaw_inertia_kg_m2", "controller")]
    if isinstance(data.get("motor"), dict):
        missing += [f"motor.{f.name}" for f in fields(MotorSpec) if f.name not in data["motor"] and f.name != "source"]
    return missing


_WARNED = set()


def load_rover(path):
    """A rover from a TOML file (validated). Keys it leaves out come from the default rover;
    which, is said once per file on stderr (a plain line: it is no error and no Python warning)."""
    data = read_toml(path, "rover file")
    rover = rover_from_dict(data, where=f"rover file {path}")
    missing = defaulted_keys(data)
    if missing and str(path) not in _WARNED:
        _WARNED.add(str(path))
        what = "it is empty" if not data else ", ".join(missing) + (" are" if len(missing) > 1 else " is") + " not given"
        print(f"sandsteer: warning: rover file {path}: {what}; taken from the default rover "
              "(sandsteer simulate --print-rover shows it)", file=sys.stderr)
    return rover
