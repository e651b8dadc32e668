"""The DC gear motors of the drive and the electrical energy they draw (SPEC §6).

A :class:`MotorSpec` is the validated, cited record of one drive motor (all four wheels use the
same) plus the rover's constant base load. The physics is the Numba kernel
:func:`sandsteer.kernels.motor.motor_supply_power`, which takes :meth:`MotorSpec.params`
(the run loop takes :meth:`MotorSpec.kernel_params`); :func:`total_supply_power` maps that
kernel over whole arrays of recorded wheel torques and speeds for post-processing, so the
formula exists once.
"""

from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from ..errors import InputError
from ..validate import check_number

_DEFAULT_SOURCE = (
    "Typical 25 mm 12 V brushed DC spur gearmotor of the Pololu 25D LP 12V class (datasheet, "
    "item 4886 at 74.83:1: 75 RPM and 60 mA no load, 0.9 A stall at 12 V), with the family's "
    "171.79:1 gearbox (about 33 RPM free at 12 V, so 6 RPM runs at about a fifth of free speed). "
    "From the datasheet: R_w = 12 V / 0.9 A = 13.3 ohm; k_t = (12 V - I_0 R_w) / omega_free = "
    "(12 - 0.8) V / (5610 RPM = 587.7 rad/s) = 0.019 N m/A; I_0 = 0.06 A (free-run current of the "
    "gearmotor, gearbox spin losses included). Estimates, to be calibrated against the study's G3 "
    "(184 J/m electrical, SPEC §6): gearbox_efficiency 0.55 (the datasheet's stall extrapolation "
    "implies 0.58 at 74.83:1; one more spur stage at ~0.9), driver_efficiency 0.9 (MOSFET H-bridge "
    "such as TB6612/DRV8833 under PWM), base_load_W (single-board controller, two idle "
    "steering servos, encoders and drivers), no_load_current_A (the datasheet figure is at free "
    "speed; at a fifth of it the friction current may differ). Calibrated (SPEC §6): base_load_W "
    "alone, from the first estimate 4.0 W (G3 gave 200.2 J/m) to 3.5 W, so that the default rover "
    "on quartz_sand with drfm at 2 ms gives G3 = 184 J/m electrical (the study's 184 +- 18 J/m); the "
    "other numbers keep their datasheet or estimated values."
)

#: Fields whose defaults are estimates rather than datasheet figures, in the order a
#: calibration should try them (base load and no-load current dominate E_elec, SPEC §6).
ESTIMATED_FIELDS = ("base_load_W", "no_load_current_A", "gearbox_efficiency", "driver_efficiency")

# how each number is checked: "positive" (> 0), "non-negative" (>= 0; zero is an idealised,
# lossless motor or rover) or "unit-interval" (in (0, 1]), the rules of validate.check_number
_RULES = {
    "gear_ratio": "positive",
    "gearbox_efficiency": "unit-interval",
    "torque_constant_Nm_per_A": "positive",
    "winding_resistance_ohm": "non-negative",
    "no_load_current_A": "non-negative",
    "driver_efficiency": "unit-interval",
    "base_load_W": "non-negative",
    "supply_voltage_V": "positive",
}


@dataclass(frozen=True)
class MotorSpec:
    """One drive motor of the rover and the rover's base load, SI units (SPEC §6).

    gear_ratio G (motor turns per wheel turn) [-]; gearbox_efficiency eta_g [-];
    torque_constant_Nm_per_A k_t (= back-EMF constant in V s/rad); winding_resistance_ohm R_w;
    no_load_current_A I_0; driver_efficiency eta_d of the PWM driver [-]; base_load_W P_base of
    controller, servos and idle drivers, counted once per rover; supply_voltage_V of the
    regulated supply (turns supply power into the current a logger measures). ``source`` says
    where the numbers come from and which are estimates (:data:`ESTIMATED_FIELDS`).
    """

    gear_ratio: float = 171.79
    gearbox_efficiency: float = 0.55
    torque_constant_Nm_per_A: float = 0.019
    winding_resistance_ohm: float = 13.3
    no_load_current_A: float = 0.06
    driver_efficiency: float = 0.9
    base_load_W: float = 3.5
    supply_voltage_V: float = 12.0
    source: str = _DEFAULT_SOURCE

    def __post_init__(self):
        for name, rule in _RULES.items():
            object.__setattr__(self, name, check_number(f"motor: {name}", getattr(self, name), rule))
        if not isinstance(self.source, str):
            raise InputError(f"motor: source must be text, got {self.source!r}")

    def params(self):
        """The motor's numbers in the order :func:`~sandsteer.kernels.motor.motor_supply_power`
        takes them after torque and speed: (G, eta_g, k_t, R_w, I_0, eta_d)."""
        return (
            self.gear_ratio,
            self.gearbox_efficiency,
            self.torque_constant_Nm_per_A,
            self.winding_resistance_ohm,
            self.no_load_current_A,
            self.driver_efficiency,
        )

    def kernel_params(self):
        """The motor and the base load as the kernels' record,
        :class:`~sandsteer.kernels.motor.MotorParams` (:meth:`params` and P_base)."""
        from ..kernels.motor import MotorParams  # Numba: not for a command that only reads the rover

        return MotorParams(*self.params(), self.base_load_W)

    def to_dict(self):
        """Field name (units in the name) -> value, as written in a rover TOML's [motor] table."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data, where="motor"):
        """A motor from a mapping of field names (a rover TOML's [motor] table); fields left
        out keep the defaults. Unknown keys and bad values raise :class:`InputError` naming
        ``where`` and the field."""
        try:
            data = dict(data)
        except (TypeError, ValueError):
            raise InputError(f"{where}: must be a table of motor fields") from None
        names = {f.name for f in fields(cls)}
        unknown = sorted(str(k) for k in set(data) - names)
        if unknown:
            raise InputError(f"{where}: unknown key(s) {', '.join(unknown)} (known: {', '.join(sorted(names))})")
        if data and "source" not in data:
            data["source"] = f"{where}: overrides of the default motor. Default: {_DEFAULT_SOURCE}"
        try:
            return replace(cls(), **data)
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None


def wheel_supply_power(motor, wheel_torque_Nm, wheel_speed_rad_s):
    """Supply power of each motor [W], SPEC §6: the kernel
    :func:`~sandsteer.kernels.motor.motor_supply_power` on every element.

    wheel_torque_Nm, wheel_speed_rad_s: broadcastable arrays, (...) torque the motor applies to
    its wheel [N m] and wheel spin rate [rad/s], both about +y_w. Returns (...) P_m / eta_d >= 0 [W],
    without the base load.
    """
    from ..kernels.motor import supply_powers

    tau, omega = _flat_pairs(wheel_torque_Nm, wheel_speed_rad_s)
    return supply_powers(tau.ravel(), omega.ravel(), *motor.params()).reshape(tau.shape)


def _flat_pairs(wheel_torque_Nm, wheel_speed_rad_s):
    """The two arrays broadcast to one shape, float64 and C-ordered (so ``ravel`` is a view)."""
    tau, omega = np.broadcast_arrays(np.asarray(wheel_torque_Nm, dtype=float),
                                     np.asarray(wheel_speed_rad_s, dtype=float))
    return np.ascontiguousarray(tau), np.ascontiguousarray(omega)


def total_supply_power(motor, wheel_torque_Nm, wheel_speed_rad_s):
    """Power the supply delivers to the whole rover [W], SPEC §6: P = sum_i P_m,i / eta_d + P_base.

    wheel_torque_Nm, wheel_speed_rad_s: (..., n_wheels) arrays (e.g. (n_steps, 4)) [N m], [rad/s].
    Returns (...) [W]; integrate over time for E_elec.
    """
    return np.sum(wheel_supply_power(motor, wheel_torque_Nm, wheel_speed_rad_s), axis=-1) + motor.base_load_W


def total_supply_current(motor, wheel_torque_Nm, wheel_speed_rad_s):
    """Current drawn from the regulated supply [A]: :func:`total_supply_power` / V, the quantity
    the study's logger measures (SPEC §8)."""
    return total_supply_power(motor, wheel_torque_Nm, wheel_speed_rad_s) / motor.supply_voltage_V


def total_mechanical_power(wheel_torque_Nm, wheel_speed_rad_s):
    """Mechanical drive power [W], SPEC §6: sum_i max(tau_i omega_i, 0) over the last axis
    (no regeneration). Arrays (..., n_wheels) [N m], [rad/s]; returns (...)."""
    from ..kernels.motor import mechanical_powers

    tau, omega = _flat_pairs(wheel_torque_Nm, wheel_speed_rad_s)
    return np.sum(mechanical_powers(tau.ravel(), omega.ravel()).reshape(tau.shape), axis=-1)
