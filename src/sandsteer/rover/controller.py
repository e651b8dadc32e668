"""The arc-following controller's gains and the steering servos (issue 16), as the validated
record of a rover file's ``[controller]`` table.

The law is ``kernels.control`` (Stanley's steering law, Hoffmann et al. 2007, plus the integral
of the yaw-rate error on the wheel-speed difference); this record holds its numbers in the units a rover
file gives them and turns them into the kernel's SI record (:meth:`ControllerSpec.kernel_params`).
Whether the controller runs at all is not the rover's: ``SimulationSettings.controller``
("none", the default, is open loop, bit for bit as before the controller existed).
"""

import math
from dataclasses import asdict, dataclass, fields, replace

from ..errors import InputError
from ..validate import check_number

#: Controllers by name (``--controller``): none is open loop, arc the feedback of kernels.control.
CONTROLLERS = ("none", "arc")
#: Where each default comes from (shown by ``--print-rover`` as comments).
NOTES = {
    "rate_hz": "the control loop's rate: 50 Hz, a hobby servo's PWM frame (20 ms); the period must be a whole number "
               "of time steps",
    "k_heading": "Stanley's heading gain (Hoffmann et al. 2007 use 1: the heading error is steered out directly)",
    "k_cross_per_s": "Stanley's cross-track gain k_e [1/s]: 1/s turns 5 mm off the arc at 4 cm/s into about 6 deg "
                     "of steering; chosen by hand on G3, not optimised",
    "soft_speed_m_s": "Stanley's softening speed [m/s] (keeps the law finite at rest); a quarter of the 4 cm/s drive",
    "k_yaw_per_s": "integral gain k_I [1/s] of the left/right wheel-speed difference on the yaw-rate error: "
                   "with the yaw rate's gain g of 0.15-0.5 (rad/s of yaw per rad/s of speed difference, sand to "
                   "kinematic) it settles in 1 / (g k_I) = 0.2-0.7 s, and is stable up to k_I = 2 / (g T_c), "
                   "200/s at 50 Hz",
    "speed_authority": "the largest left/right speed difference as a fraction of the FL feed-forward speed "
                       "(anti-windup of the integral)",
    "steer_rate_deg_per_s": "steering slew-rate limit [deg/s], well below a hobby servo's no-load speed "
                            "(about 0.1 s per 60 deg, 600 deg/s), so the servo always follows the command",
    "servo_efficiency": "estimate: a hobby servo's small DC motor and plastic gear train (about 0.6 x 0.6); the "
                        "electrical energy of a steering step is its work against the sand's pivot moment divided by "
                        "this. Holding a position is not charged separately: the base load of [motor] already counts "
                        "two idle servos",
}


@dataclass(frozen=True)
class ControllerSpec:
    """The gains of the arc controller (``kernels.control``) and the steering servos'
    efficiency; every default is documented in :data:`NOTES`."""

    rate_hz: float = 50.0
    k_heading: float = 1.0
    k_cross_per_s: float = 1.0
    soft_speed_m_s: float = 0.01
    k_yaw_per_s: float = 10.0
    speed_authority: float = 0.5
    steer_rate_deg_per_s: float = 60.0
    servo_efficiency: float = 0.35

    def __post_init__(self):
        for name in ("rate_hz", "soft_speed_m_s", "steer_rate_deg_per_s"):
            object.__setattr__(self, name, check_number(f"controller: {name}", getattr(self, name), "positive"))
        for name in ("k_heading", "k_cross_per_s", "k_yaw_per_s", "speed_authority"):
            object.__setattr__(self, name, check_number(f"controller: {name}", getattr(self, name), "non-negative"))
        object.__setattr__(self, "servo_efficiency",
                           check_number("controller: servo_efficiency", self.servo_efficiency, "unit-interval"))

    def period_steps(self, dt_s):
        """The control period T_c = 1 / rate_hz in time steps of dt_s [s]; refused
        (``InputError``) unless it is a whole number of steps (the zero-order hold updates at
        steps only)."""
        ratio = 1.0 / (self.rate_hz * dt_s)
        steps = round(ratio)
        if steps < 1 or abs(ratio - steps) > 1e-9 * max(1.0, ratio):
            raise InputError(f"controller: rate_hz {self.rate_hz:g} Hz gives a control period of "
                             f"{1e3 / self.rate_hz:g} ms, not a whole number of {1e3 * dt_s:g} ms time steps")
        return int(steps)

    def kernel_params(self, rover, radius_m, feedforward_steer_rad, dt_s, enabled):
        """The kernel's record ``kernels.control.ControllerParams`` for ``rover`` on the arc of
        radius_m [m], around the strategy's steering angles (2-tuple [rad]), at step dt_s [s]."""
        import numpy as np

        from ..kernels.control import ControllerParams  # Numba: not for a command that only reads the rover

        pivots = rover.pivots_m()
        return ControllerParams(
            # open loop reads no period: a rate that fits no whole number of steps is refused only when used
            bool(enabled), self.period_steps(dt_s) if enabled else 1, float(self.k_heading), float(self.k_cross_per_s),
            float(self.soft_speed_m_s), float(self.k_yaw_per_s), float(self.speed_authority), math.radians(rover.steer_limit_deg),
            math.radians(self.steer_rate_deg_per_s), float(radius_m),
            float(self.servo_efficiency), tuple(float(a) for a in feedforward_steer_rad),
            np.ascontiguousarray(pivots[:2], dtype=float), float(rover.pivot_offset_m),
            float(rover.wheelbase_m))

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, data, where="controller"):
        """Gains from a rover file's [controller] table; keys left out keep the defaults."""
        if not isinstance(data, dict):
            raise InputError(f"{where}: must be a table of controller gains")
        names = {f.name for f in fields(cls)}
        unknown = sorted(str(k) for k in set(data) - names)
        if unknown:
            raise InputError(f"{where}: unknown key(s) {', '.join(unknown)} (known: {', '.join(sorted(names))})")
        try:
            return replace(cls(), **data)
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None


def check_controller(name):
    """``name`` if it is one of :data:`CONTROLLERS`, else ``InputError``."""
    if name not in CONTROLLERS:
        raise InputError(f"unknown controller {name!r} (choose from {', '.join(CONTROLLERS)})")
    return name
