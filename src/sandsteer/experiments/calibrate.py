"""Calibration: pulling the model's uncertain numbers toward measurements (SPEC §4.4, §6, §8).

Two fits, by least squares (``scipy.optimize.least_squares``), each reporting its values with
one-sigma uncertainties from the Jacobian at the optimum (covariance s^2 (J^T J)^-1, s^2 the
residual sum of squares over the degrees of freedom) and the RMS residuals before and after:

* **media scale** (zeta for drfm, xi_n for rft3d), on the log of a factor on the medium's scale,
  from measured static sinkages (each trial's static heave/pitch/roll equilibrium, SPEC §5,
  against its four measured sinkages) and/or from recorded paths (each configuration simulated
  for the trial's duration; the positions at the same times since the start compared). The
  trajectory does not depend on the motor parameters (speeds are prescribed, SPEC §6), so the
  scale is fitted first.
* **motor parameters**, from the current logs: every configuration is simulated once at the
  (fitted) scale, and its recorded drive torques give the supply current in closed form for
  any motor parameters (:func:`sandsteer.rover.motor.total_supply_current`), so the fit needs
  no further simulation. Residuals are the measured and modelled currents averaged over bins of
  :data:`CURRENT_BIN_S`.

Identifiability of the motor parameters. While every motor drives, the supply power is
P = P_base + sum_i [a w_i (T_i + T_0) + c (T_i + T_0)^2], with T_i = tau_i / G and w_i = G omega_i
the motor-side torque and speed, and only four combinations of the six parameters enter:
a = 1 / (eta_g eta_d), T_0 = k_t I_0 eta_g, c = R_w / (k_t^2 eta_g^2 eta_d) and P_base. So k_t,
I_0 and R_w scaled by (s, 1/s, s^2) give the same current exactly, and so do eta_d with the
others; a set of parameters is fitted only if its columns of d(log a, log T_0, log c, P_base) /
d(log parameters) have full rank (:func:`check_structure`). By default ``motor`` fits base_load_W
and no_load_current_A, the two that dominate the electrical energy (SPEC §6); k_t and G stay at
their datasheet values. Whether the data separate what the structure allows is reported as the
correlations of the fitted parameters: base load and no-load current are told apart only by the
no-load loss changing with motor speed (trials at different wheel speeds, or wheels spinning in
the air, SPEC §8), and by the copper loss of I_0 changing with torque.
"""

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import least_squares

from ..errors import InputError
from ..integration import DEFAULT_INTEGRATION
from ..rover.motor import total_supply_current
from ..rover.simulate import prepare_wheels, static_equilibrium
from ..units import RAD_S_PER_RPM
from .evaluate import simulate_configuration

#: Width of the bins the current is averaged over before the motor fit [s]: long enough to
#: average the logger noise (+-0.01 A over 250 samples) and the lug ripple of the torques, short
#: enough to keep the settling transient (about a second, SPEC §5).
CURRENT_BIN_S = 0.25
#: Weights of the scale fit: residuals are divided by these assumed uncertainties (a measured
#: static sinkage to about 0.5 mm; a simulated position against a recorded one to about 5 mm).
SINKAGE_SIGMA_M = 0.5e-3
PATH_SIGMA_M = 5e-3
#: Times at which positions are compared in the path fit [s].
PATH_STEP_S = 0.1
#: Correlation above which two fitted parameters are reported as poorly separated (warned),
#: and above which the fit is refused as unidentifiable by these data.
WARN_CORRELATION = 0.99
REFUSE_CORRELATION = 0.99999

MOTOR_FIELDS = ("base_load_W", "no_load_current_A", "gearbox_efficiency", "winding_resistance_ohm",
                "torque_constant_Nm_per_A", "driver_efficiency")
#: --fit names: "scale", "motor" (the default motor set) and one name per motor parameter.
FIT_NAMES = {
    "base_load": "base_load_W",
    "no_load_current": "no_load_current_A",
    "gearbox_efficiency": "gearbox_efficiency",
    "winding_resistance": "winding_resistance_ohm",
    "torque_constant": "torque_constant_Nm_per_A",
    "driver_efficiency": "driver_efficiency",
}
DEFAULT_MOTOR_FIT = ("base_load_W", "no_load_current_A")
_EFFICIENCIES = ("gearbox_efficiency", "driver_efficiency")
# d(log a, log T_0, log c) / d(log parameter), and P_base apart (SPEC §6 algebra above)
_STRUCTURE = {
    "gearbox_efficiency": (-1.0, 1.0, -2.0, 0.0),
    "torque_constant_Nm_per_A": (0.0, 1.0, -2.0, 0.0),
    "winding_resistance_ohm": (0.0, 0.0, 1.0, 0.0),
    "no_load_current_A": (0.0, 1.0, 0.0, 0.0),
    "driver_efficiency": (-1.0, 0.0, -1.0, 0.0),
    "base_load_W": (0.0, 0.0, 0.0, 1.0),
}


def parse_fit(text):
    """(fit the scale?, motor fields in a fixed order) of a --fit list such as
    'scale,motor' or 'scale,base_load,gearbox_efficiency'."""
    items = [item.strip() for item in str(text).split(",") if item.strip()]
    if not items:
        raise InputError("--fit: give a comma list of scale, motor, " + ", ".join(FIT_NAMES))
    scale, motor = False, []
    for item in items:
        if item == "scale":
            scale = True
        elif item == "motor":
            motor += DEFAULT_MOTOR_FIT
        elif item in FIT_NAMES:
            motor.append(FIT_NAMES[item])
        else:
            raise InputError(f"--fit: unknown name {item!r} (choose from scale, motor, {', '.join(FIT_NAMES)})")
    motor = tuple(f for f in MOTOR_FIELDS if f in motor)
    check_structure(motor)
    return scale, motor


def check_structure(fields):
    """Refuse a set of motor parameters that the current cannot identify whatever the data:
    their columns of the map to (log a, log T_0, log c, P_base) must be independent."""
    if not fields:
        return
    matrix = np.array([_STRUCTURE[f] for f in fields]).T
    if np.linalg.matrix_rank(matrix) < len(fields):
        raise InputError(f"--fit: {', '.join(fields)} cannot all be fitted from current logs: the current depends "
                         "on the motor only through 1/(eta_g eta_d), k_t I_0 eta_g, R_w/(k_t^2 eta_g^2 eta_d) and "
                         "the base load (k_t, I_0, R_w scaled by s, 1/s, s^2 give the same current); fit fewer")


@dataclass(frozen=True)
class ParameterFit:
    """One least-squares fit: names, start and fitted values, one-sigma uncertainties, the
    correlation matrix of the fitted values, RMS residuals before and after (in ``unit``),
    the residual count, simulations spent and warnings."""

    kind: str
    names: tuple
    start: tuple
    value: tuple
    sigma: tuple
    correlation: tuple
    rms_before: float
    rms_after: float
    residual_unit: str
    residuals: int
    simulations: int = 0
    warnings: tuple = ()

    def to_dict(self):
        return {"kind": self.kind, "residual_unit": self.residual_unit, "residuals": self.residuals,
                "rms_before": self.rms_before, "rms_after": self.rms_after, "simulations": self.simulations,
                "parameters": {n: {"start": s, "value": v, "sigma": e, "change_rel": v / s - 1.0 if s else None}
                               for n, s, v, e in zip(self.names, self.start, self.value, self.sigma)},
                "correlation": [list(row) for row in self.correlation], "warnings": list(self.warnings)}


def _covariance(result, dof_residuals):
    """s^2 (J^T J)^-1 at the optimum and the correlations (pinv: a singular J^T J gives inf sigma)."""
    jac = np.atleast_2d(result.jac)
    n = jac.shape[1]
    dof = max(1, dof_residuals - n)
    s2 = 2.0 * result.cost / dof
    jtj = jac.T @ jac
    try:
        inv = np.linalg.inv(jtj)
    except np.linalg.LinAlgError:
        inv = np.full((n, n), np.inf)
    cov = s2 * inv
    d = np.sqrt(np.abs(np.diag(inv)))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = inv / np.outer(d, d)
    return cov, np.nan_to_num(corr, nan=1.0)


def _correlation_warnings(names, corr):
    warnings, refuse = [], None
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            rho = float(corr[i, j])
            if abs(rho) > REFUSE_CORRELATION:
                refuse = (names[i], names[j], rho)
            elif abs(rho) > WARN_CORRELATION:
                warnings.append(f"{names[i]} and {names[j]} are poorly separated by these logs (correlation "
                                f"{rho:+.4f}): trials at other wheel speeds or in the air would separate them")
    return warnings, refuse


# --- media scale ---------------------------------------------------------------------------


def fit_scale(rover, medium, model, static_trials=(), path_trials=(), dt_s=DEFAULT_INTEGRATION.dt_s, max_nfev=8):
    """Fit the media scale (SPEC §4.4) to measured static sinkages and/or recorded paths.

    static_trials: trials with ``static_sinkage_m``; path_trials: evaluated trials
    (:class:`~.evaluate.EvaluatedTrial`) whose joined xy is in the arc's frame. The parameter is
    log(k), scale = k * medium.scale(model); sinkage residuals are weighted by
    :data:`SINKAGE_SIGMA_M`, positions by :data:`PATH_SIGMA_M`. Returns the :class:`ParameterFit`
    of the scale [N/m^3] (residuals in units of those sigmas) and the calibrated medium.
    """
    if not static_trials and not path_trials:
        raise InputError("scale fit: no trial has static_sinkage_mm or a pose log to fit the scale to")
    wheels = prepare_wheels(rover)
    scale0 = medium.scale(model)
    count = {"simulations": 0}
    cache = {}
    path_data = []
    for ev in path_trials:
        t = np.arange(PATH_STEP_S, ev.joined.duration_s + 1e-9, PATH_STEP_S)
        xy = np.column_stack([np.interp(t, ev.joined.time_s, ev.joined.xy_m[:, k]) for k in (0, 1)])
        path_data.append((ev, t, xy))

    def residual(x):
        key = round(float(x[0]), 12)
        if key in cache:
            return cache[key]
        med = medium.with_scale(model, scale0 * math.exp(x[0]))
        parts = []
        for trial in static_trials:
            steer = tuple(math.radians(a) for a in trial.command.steer_deg)
            eq = static_equilibrium(rover, wheels, med, model, steer)
            parts.append((np.array(eq.sinkage_m) - np.array(trial.static_sinkage_m)) / SINKAGE_SIGMA_M)
        for ev, t, xy in path_data:
            sim = simulate_configuration(ev.trial, rover, med, ev.joined.duration_s, model, dt_s, wheels)
            count["simulations"] += 1
            tr = sim.trajectory
            if not sim.summary["status"].startswith("ok"):
                raise InputError(f"scale fit: the simulation of {ev.trial.name} at scale {med.scale(model):.4g} N/m^3 "
                                 f"failed ({sim.summary['status']})")
            sxy = np.column_stack([np.interp(t, tr["time_s"], tr[c]) for c in ("x_m", "y_m")])
            parts.append(((sxy - xy) / PATH_SIGMA_M).ravel())
        cache[key] = np.concatenate(parts)
        return cache[key]

    r0 = residual(np.array([0.0]))
    # a 1 % step in log(k): the centroid rule makes the sand force a fine staircase in depth,
    # which a relative step near machine precision would see as an infinite slope
    result = least_squares(residual, [0.0], diff_step=1e-2, bounds=([math.log(0.1)], [math.log(10.0)]),
                           x_scale=[0.1], xtol=1e-4, ftol=1e-8, max_nfev=max_nfev)
    cov, _ = _covariance(result, len(r0))
    k = math.exp(float(result.x[0]))
    scale = scale0 * k
    sigma = scale * math.sqrt(max(cov[0, 0], 0.0))
    warnings = []
    if result.status == 0:
        warnings.append(f"scale fit stopped after {max_nfev} evaluations before converging")
    if abs(abs(float(result.x[0])) - math.log(10.0)) < 1e-3:
        warnings.append(f"the scale reached the bound of its search ({k:.3g} x the start): the data ask for a "
                        "scale outside 0.1-10 x, or something else is wrong (units, frame, configuration)")
    fit = ParameterFit(
        kind="scale " + "+".join(p for p, on in (("static sinkage", static_trials), ("paths", path_trials)) if on),
        names=("scale_N_per_m3",), start=(scale0,), value=(scale,), sigma=(sigma,), correlation=((1.0,),),
        rms_before=float(np.sqrt(np.mean(r0**2))), rms_after=float(np.sqrt(np.mean(result.fun**2))),
        residual_unit="sigma (sinkage 0.5 mm, position 5 mm)", residuals=len(r0),
        simulations=count["simulations"], warnings=tuple(warnings))
    return fit, medium.with_scale(model, scale)


# --- motor ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class CurrentData:
    """What the motor fit compares, per trial: name, the measured bin means of the current [A],
    the drive torques (M, 4) [N m] of the simulation (zeros in the air), wheel speeds (4,)
    [rad/s], the bin of each torque sample, and the supply voltage [V]."""

    name: str
    measured_A: np.ndarray
    torque_Nm: np.ndarray
    speed_rad_s: np.ndarray
    sample_bin: np.ndarray
    voltage_V: float


def _bin_means(t, values, n_bins):
    index = np.minimum((t / CURRENT_BIN_S).astype(int), n_bins - 1)
    return np.bincount(index, values, n_bins) / np.maximum(np.bincount(index, None, n_bins), 1), index


def current_data(evaluated, rover, medium, model, dt_s=DEFAULT_INTEGRATION.dt_s, air=()):
    """Simulate each evaluated trial's configuration once (SPEC §6: the torques do not depend on
    the motor) and pair its binned measured current with the simulated torques; trials in the
    air (``air``: (trial, CurrentLog) pairs) need no simulation: their wheels carry no torque."""
    wheels = prepare_wheels(rover) if evaluated else None
    data, simulations = [], 0
    for ev in evaluated:
        j = ev.joined
        if j.current_A is None:
            continue
        n_bins = max(1, math.floor(j.duration_s / CURRENT_BIN_S))
        used = j.current_time_s <= n_bins * CURRENT_BIN_S
        measured, _ = _bin_means(j.current_time_s[used], j.current_A[used], n_bins)
        # every step sampled: the current is not linear in the torque (copper loss), so bin means
        # of 100 Hz samples of a rippling torque are biased (2 % on the base load of a 4 s drive)
        sim = simulate_configuration(ev.trial, rover, medium, n_bins * CURRENT_BIN_S, model, dt_s, wheels,
                                     sample_hz=1.0 / dt_s)
        simulations += 1
        tr = sim.trajectory
        torque = np.column_stack([tr[f"{w}_drive_torque_Nm"] for w in ("fl", "fr", "rl", "rr")])
        keep = tr["time_s"] < n_bins * CURRENT_BIN_S
        _, index = _bin_means(tr["time_s"][keep], tr["time_s"][keep], n_bins)
        data.append(CurrentData(ev.trial.name, measured, torque[keep],
                                np.array(ev.trial.command.wheel_rpm) * RAD_S_PER_RPM, index, ev.trial.voltage_V))
    for trial, log in air:
        t = log.time_s - log.time_s[0]
        n_bins = max(1, math.floor(t[-1] / CURRENT_BIN_S))
        used = t <= n_bins * CURRENT_BIN_S
        measured, _ = _bin_means(t[used], log.current_A[used], n_bins)
        data.append(CurrentData(trial.name, measured, np.zeros((n_bins, 4)),
                                np.array(trial.command.wheel_rpm) * RAD_S_PER_RPM, np.arange(n_bins), trial.voltage_V))
    if not data:
        raise InputError("motor fit: no trial has a current log")
    return data, simulations


def modelled_current(motor, data):
    """(sum of bins,) modelled bin-mean supply current [A] of every trial, concatenated."""
    out = []
    for d in data:
        current = total_supply_current(replace(motor, supply_voltage_V=d.voltage_V), d.torque_Nm, d.speed_rad_s)
        n = len(d.measured_A)
        out.append(np.bincount(d.sample_bin, current, n) / np.maximum(np.bincount(d.sample_bin, None, n), 1))
    return np.concatenate(out)


def fit_motor(motor, data, fields=DEFAULT_MOTOR_FIT, simulations=0):
    """Fit the motor parameters ``fields`` (SPEC §6) to the binned currents of ``data``, on
    their logarithms (positive; efficiencies at most 1). Returns the :class:`ParameterFit` and
    the fitted :class:`~sandsteer.rover.motor.MotorSpec`; refuses (InputError) parameters these
    data cannot separate (correlation above :data:`REFUSE_CORRELATION`) or that do not change the
    current at all (gearbox and winding parameters when every trial is in the air)."""
    check_structure(fields)
    measured = np.concatenate([d.measured_A for d in data])
    start = np.array([getattr(motor, f) for f in fields])
    floors = np.array([1e-9 if f != "base_load_W" else 1e-6 for f in fields])
    start_log = np.log(np.maximum(start, floors))

    def spec(x):
        return replace(motor, **{f: float(math.exp(v)) for f, v in zip(fields, x)})

    def residual(x):
        return modelled_current(spec(x), data) - measured

    r0 = residual(start_log)
    upper = [0.0 if f in _EFFICIENCIES else np.inf for f in fields]
    result = least_squares(residual, start_log, bounds=(np.full(len(fields), -np.inf), upper), x_scale=1.0,
                           xtol=1e-12, ftol=1e-14, gtol=1e-14, max_nfev=200)
    jac = np.atleast_2d(result.jac)
    dead = [f for f, col in zip(fields, jac.T) if not np.any(np.abs(col) > 1e-12)]
    if dead:
        raise InputError(f"motor fit: {', '.join(dead)} do not change the modelled current in these trials "
                         "(no torque on the wheels?): fit fewer")
    cov, corr = _covariance(result, len(measured))
    warnings, refuse = _correlation_warnings(fields, corr)
    if refuse:
        raise InputError(f"motor fit: {refuse[0]} and {refuse[1]} cannot be told apart by these logs "
                         f"(correlation {refuse[2]:+.6f}): fit one of them, or add trials at other wheel speeds "
                         "or in the air")
    fitted = spec(result.x)
    value = np.exp(result.x)
    sigma = value * np.sqrt(np.maximum(np.diag(cov), 0.0))
    at_bound = [f for f, v in zip(fields, result.x) if f in _EFFICIENCIES and v > -1e-9]
    warnings += [f"{f} reached its bound 1" for f in at_bound]
    fit = ParameterFit(kind="motor (binned supply current)", names=tuple(fields), start=tuple(map(float, start)),
                       value=tuple(map(float, value)), sigma=tuple(map(float, sigma)),
                       correlation=tuple(tuple(map(float, row)) for row in corr),
                       rms_before=float(np.sqrt(np.mean(r0**2))), rms_after=float(np.sqrt(np.mean(result.fun**2))),
                       residual_unit="A", residuals=len(measured), simulations=simulations, warnings=tuple(warnings))
    return fit, fitted
