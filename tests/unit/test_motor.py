"""DC gear-motor drive energy (SPEC §6): the kernel against hand-computed values and a plain
transcription of the SPEC, its invariants (no energy back, symmetry, electrical >= mechanical),
and the validated, cited MotorSpec record."""

import dataclasses
import inspect
import math
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sandsteer.errors import InputError
from sandsteer.kernels.motor import mechanical_power, motor_supply_power
from sandsteer.rover.motor import (
    ESTIMATED_FIELDS,
    MotorSpec,
    total_mechanical_power,
    total_supply_current,
    total_supply_power,
    wheel_supply_power,
)

RPM = 2.0 * math.pi / 60.0

# a hand-friendly motor: G, eta_g, k_t, R_w, I_0, eta_d
HAND = (100.0, 0.5, 0.02, 4.0, 0.1, 0.8)


def spec_supply_power(tau, omega, G, eta_g, k_t, R_w, I_0, eta_d):
    """SPEC §6 written out literally, as the test's own reference (plain Python)."""
    if tau * omega >= 0.0:
        tau_m = tau / (G * eta_g)
    else:
        tau_m = tau * eta_g / G
    omega_m = G * omega
    sign = 0.0 if omega_m == 0.0 else math.copysign(1.0, omega_m)
    I_m = tau_m / k_t + I_0 * sign
    P_m = I_m**2 * R_w + k_t * omega_m * I_m
    return max(P_m, 0.0) / eta_d, I_m


def no_load_power(omega, G, eta_g, k_t, R_w, I_0, eta_d):
    """Supply power of a motor turning its wheel at omega with no torque: k_t omega_m I_0 + I_0^2 R_w."""
    return (k_t * G * abs(omega) * I_0 + I_0**2 * R_w) / eta_d


# --- strategies ------------------------------------------------------------------------------

# zero or physically meaningful magnitudes: below 1e-9 products underflow into subnormals and
# the comparisons would test round-off rather than the model
magnitudes = st.one_of(st.just(0.0), st.floats(1e-9, 5.0))
signs = st.sampled_from([1.0, -1.0])
signed = st.builds(lambda m, s: m * s, magnitudes, signs)
motors = st.tuples(
    st.floats(1.0, 1000.0),  # G
    st.floats(0.05, 1.0),  # eta_g
    st.floats(1e-3, 1.0),  # k_t
    st.floats(0.0, 50.0),  # R_w
    st.floats(0.0, 1.0),  # I_0
    st.floats(0.05, 1.0),  # eta_d
)
hypothesis_settings = settings(max_examples=300, deadline=None)  # the first call compiles


# --- hand-computed cases ----------------------------------------------------------------------


def test_driving_hand_computed():
    # tau_m = 0.5 / (100 * 0.5) = 0.01 N m; I = 0.01 / 0.02 + 0.1 = 0.6 A; omega_m = 200 rad/s
    # P_m = 0.6^2 * 4 + 0.02 * 200 * 0.6 = 1.44 + 2.4 = 3.84 W; P = 3.84 / 0.8 = 4.8 W
    power, current = motor_supply_power(0.5, 2.0, *HAND)
    assert power == pytest.approx(4.8, rel=1e-12)
    assert current == pytest.approx(0.6, rel=1e-12)


def test_back_driven_hand_computed():
    # light back-driving, the gearbox loses on the way in: tau_m = -0.1 * 0.5 / 100 = -5e-4 N m;
    # I = -0.025 + 0.1 = 0.075 A; P_m = 0.075^2 * 4 + 0.02 * 200 * 0.075 = 0.0225 + 0.3 = 0.3225 W
    power, current = motor_supply_power(-0.1, 2.0, *HAND)
    assert power == pytest.approx(0.3225 / 0.8, rel=1e-12)
    assert current == pytest.approx(0.075, rel=1e-12)
    # with the driving formula tau / (G eta_g) it would be I = -0.1 + 0.1 = 0: P = 0
    # generating: tau_m = -0.0025 N m, I = -0.125 + 0.1 = -0.025 A,
    # P_m = 0.025^2 * 4 - 0.02 * 200 * 0.025 = 0.0025 - 0.1 < 0: clipped, nothing comes back
    power, current = motor_supply_power(-0.5, 2.0, *HAND)
    assert power == 0.0
    assert current == pytest.approx(-0.025, rel=1e-12)
    # plugging: a large overhauling torque at a crawl. tau_m = -0.1 N m, I = -5 + 0.1 = -4.9 A,
    # omega_m = 1 rad/s: P_m = 4.9^2 * 4 - 0.02 * 1 * 4.9 = 96.04 - 0.098 = 95.942 W. Holding the
    # speed needs a reversed voltage, which the supply pays for.
    power, current = motor_supply_power(-20.0, 0.01, *HAND)
    assert power == pytest.approx(95.942 / 0.8, rel=1e-12)
    assert current == pytest.approx(-4.9, rel=1e-12)


@pytest.mark.parametrize("tau", [0.5, -0.5])
def test_stall_costs_copper_loss_only(tau):
    # omega = 0: no back-EMF, no no-load current; I = tau / (G eta_g k_t) = +-0.5 A, P = 0.25 * 4 / 0.8
    power, current = motor_supply_power(tau, 0.0, *HAND)
    assert power == pytest.approx(1.25, rel=1e-12)
    assert current == pytest.approx(math.copysign(0.5, tau), rel=1e-12)
    assert mechanical_power(tau, 0.0) == 0.0


@pytest.mark.parametrize("omega", [2.0, -2.0, 1e-3, -37.0])
@pytest.mark.parametrize("tau", [0.0, -0.0])
def test_zero_torque_costs_no_load_power(tau, omega):
    power, current = motor_supply_power(tau, omega, *HAND)
    G, eta_g, k_t, R_w, I_0, eta_d = HAND
    omega_m = G * abs(omega)
    assert power == pytest.approx((k_t * omega_m * I_0 + I_0**2 * R_w) / eta_d, rel=1e-12)
    assert current == pytest.approx(math.copysign(I_0, omega), rel=1e-12)


def test_at_rest_without_torque_costs_nothing():
    assert motor_supply_power(0.0, 0.0, *HAND) == (0.0, 0.0)


# --- against a transcription of the SPEC -------------------------------------------------------


def test_kernel_matches_spec_transcription_on_random_inputs():
    rng = np.random.default_rng(20240611)
    n = 3000
    tau = rng.uniform(-3.0, 3.0, n)
    omega = rng.uniform(-3.0, 3.0, n)
    tau[::17] = 0.0  # zero torque at speed
    omega[::23] = 0.0  # stall
    gears = rng.uniform(1.0, 500.0, n)
    eta_g = rng.uniform(0.1, 1.0, n)
    k_t = rng.uniform(0.002, 0.5, n)
    R_w = rng.uniform(0.0, 30.0, n)
    I_0 = rng.uniform(0.0, 0.5, n)
    eta_d = rng.uniform(0.1, 1.0, n)
    for i in range(n):
        args = (tau[i], omega[i], gears[i], eta_g[i], k_t[i], R_w[i], I_0[i], eta_d[i])
        power, current = motor_supply_power(*args)
        want_power, want_current = spec_supply_power(*args)
        assert power == pytest.approx(want_power, rel=1e-12, abs=1e-15)
        assert current == pytest.approx(want_current, rel=1e-12, abs=1e-15)


# --- invariants --------------------------------------------------------------------------------


@hypothesis_settings
@given(magnitudes, magnitudes, signs, motors)
def test_electrical_at_least_mechanical_when_driving(tau_abs, omega_abs, sign, motor):
    tau, omega = sign * tau_abs, sign * omega_abs  # tau omega >= 0
    G, eta_g, k_t, R_w, I_0, eta_d = motor
    power, current = motor_supply_power(tau, omega, *motor)
    mech = mechanical_power(tau, omega)
    assert mech == pytest.approx(tau * omega, rel=1e-15)
    # P_m >= tau omega / eta_g: the gearbox loss is paid on the way out, the driver's on top
    assert power >= mech / (eta_g * eta_d) * (1.0 - 1e-12)
    assert power >= mech * (1.0 - 1e-12)
    # the current flows with the motion (no sign flip while driving)
    assert current * sign >= 0.0


@hypothesis_settings
@given(signed, signed, motors)
def test_power_is_never_negative(tau, omega, motor):
    power, _ = motor_supply_power(tau, omega, *motor)
    assert power >= 0.0 and math.isfinite(power)
    assert mechanical_power(tau, omega) >= 0.0


@hypothesis_settings
@given(signed, signed, motors)
def test_driving_backward_costs_the_same_as_forward(tau, omega, motor):
    power, current = motor_supply_power(tau, omega, *motor)
    mirrored_power, mirrored_current = motor_supply_power(-tau, -omega, *motor)
    assert mirrored_power == power
    assert mirrored_current == -current
    assert mechanical_power(-tau, -omega) == mechanical_power(tau, omega)


@hypothesis_settings
@given(st.floats(1e-9, 5.0), st.floats(1e-9, 5.0), signs, motors)
def test_back_driven_motor_never_returns_energy(tau_abs, omega_abs, sign, motor):
    tau, omega = -sign * tau_abs, sign * omega_abs  # tau omega < 0
    G, eta_g, k_t, R_w, I_0, eta_d = motor
    power, current = motor_supply_power(tau, omega, *motor)
    assert mechanical_power(tau, omega) == 0.0
    assert power >= 0.0
    # the wheel's torque reaches the motor through the gearbox, reduced by eta_g
    torque_current = tau_abs * eta_g / (G * k_t)
    assert current == pytest.approx(sign * (I_0 - torque_current), rel=1e-9, abs=1e-12)
    idle = no_load_power(omega, *motor)
    if torque_current <= I_0:
        # the wheel only helps the motor against its own friction: between 0 and the no-load cost
        assert power <= idle * (1.0 + 1e-12)
    elif R_w > 0.0 and torque_current - I_0 <= k_t * G * omega_abs / R_w * (1.0 - 1e-9):
        # generating (the current reverses but stays under back-EMF / R_w): clipped, not negative
        assert power == 0.0
    # back-driving never costs more than driving the same torque at the same speed
    driving_power, _ = motor_supply_power(-tau, omega, *motor)
    assert power <= driving_power * (1.0 + 1e-12)


@hypothesis_settings
@given(signed, signed, st.floats(1.0, 1000.0))
def test_ideal_motor_turns_mechanical_into_electrical_one_to_one(tau, omega, gear):
    # no losses (eta = 1, R_w = 0, I_0 = 0): the supply pays exactly the mechanical power
    power, _ = motor_supply_power(tau, omega, gear, 1.0, 0.05, 0.0, 0.0, 1.0)
    assert power == pytest.approx(mechanical_power(tau, omega), rel=1e-12, abs=1e-300)


# --- MotorSpec -----------------------------------------------------------------------------------

FIELDS = (
    "gear_ratio",
    "gearbox_efficiency",
    "torque_constant_Nm_per_A",
    "winding_resistance_ohm",
    "no_load_current_A",
    "driver_efficiency",
)


def test_params_are_in_the_kernels_order():
    kernel = getattr(motor_supply_power, "py_func", motor_supply_power)  # plain under NUMBA_DISABLE_JIT
    names = tuple(inspect.signature(kernel).parameters)
    assert names[:2] == ("wheel_torque_Nm", "wheel_speed_rad_s")
    assert names[2:] == FIELDS
    motor = MotorSpec(gear_ratio=101.0, gearbox_efficiency=0.61, torque_constant_Nm_per_A=0.021,
                      winding_resistance_ohm=7.5, no_load_current_A=0.07, driver_efficiency=0.93)
    assert motor.params() == (101.0, 0.61, 0.021, 7.5, 0.07, 0.93)
    assert motor_supply_power(0.2, 0.6, *motor.params()) == spec_supply_power(0.2, 0.6, *motor.params())


def test_default_motor_is_cited_and_marks_its_estimates():
    motor = MotorSpec()
    assert motor.supply_voltage_V == 12.0
    assert len(motor.source) > 200 and "estimate" in motor.source.lower()
    field_names = {f.name for f in dataclasses.fields(MotorSpec)}
    assert set(ESTIMATED_FIELDS) <= field_names
    assert {"base_load_W", "no_load_current_A"} <= set(ESTIMATED_FIELDS)  # the dominant terms
    for name in ESTIMATED_FIELDS:
        assert name in motor.source


def test_default_motor_can_drive_the_reference_rover():
    """The defaults describe a motor that does the job: the sweep's fastest wheel (1.5 x 6 RPM)
    is well below free speed at 12 V, and the stall torque at the wheel exceeds what a 0.06 m
    wheel of a 3 kg rover could ever transmit (its whole share of the weight at unit traction)."""
    m = MotorSpec()
    free_wheel_speed = (m.supply_voltage_V - m.no_load_current_A * m.winding_resistance_ohm) / (
        m.torque_constant_Nm_per_A * m.gear_ratio)
    assert free_wheel_speed > 2.0 * 1.5 * 6.0 * RPM
    stall_wheel_torque = (m.torque_constant_Nm_per_A * (m.supply_voltage_V / m.winding_resistance_ohm
                                                        - m.no_load_current_A) * m.gear_ratio * m.gearbox_efficiency)
    assert stall_wheel_torque > 3.0 * 9.81 / 4 * 0.06


def test_default_idle_power_is_below_the_studys_g3_power():
    """Idle losses alone (base load plus four motors turning without torque at G3's wheel speeds)
    must stay under what the study measured for G3 (184 J/m) at the no-slip rim speed: the
    torque adds to them and slip only lowers the speed."""
    m = MotorSpec()
    omegas = np.array([6.0, 7.2, 4.8, 7.2]) * RPM
    idle = total_supply_power(m, np.zeros((1, 4)), omegas[None, :])[0]
    measured_upper = 184.0 * float(np.mean(omegas)) * 0.06
    assert 0.3 * measured_upper < idle < measured_upper


POSITIVE = ("gear_ratio", "torque_constant_Nm_per_A", "supply_voltage_V")
NON_NEGATIVE = ("winding_resistance_ohm", "no_load_current_A", "base_load_W")
EFFICIENCIES = ("gearbox_efficiency", "driver_efficiency")


@pytest.mark.parametrize("name", POSITIVE + NON_NEGATIVE + EFFICIENCIES)
@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf, True, "1.0", None])
def test_bad_values_are_rejected_naming_the_field(name, bad):
    with pytest.raises(InputError, match=name):
        MotorSpec(**{name: bad})


@pytest.mark.parametrize("name", POSITIVE + EFFICIENCIES)
def test_zero_is_rejected_where_it_means_nothing(name):
    with pytest.raises(InputError, match=name):
        MotorSpec(**{name: 0})


@pytest.mark.parametrize("name", EFFICIENCIES)
def test_efficiencies_above_one_are_rejected(name):
    with pytest.raises(InputError, match=rf"{name}.*\(0, 1\]"):
        MotorSpec(**{name: 1.01})
    assert getattr(MotorSpec(**{name: 1}), name) == 1.0


@pytest.mark.parametrize("name", NON_NEGATIVE)
def test_zero_losses_are_allowed(name):
    assert getattr(MotorSpec(**{name: 0}), name) == 0.0


def test_spec_is_frozen_and_numbers_become_floats():
    motor = MotorSpec(gear_ratio=150)
    assert type(motor.gear_ratio) is float
    with pytest.raises(dataclasses.FrozenInstanceError):
        motor.gear_ratio = 3.0
    assert dataclasses.replace(motor, base_load_W=2.5).base_load_W == 2.5
    with pytest.raises(InputError, match="base_load_W"):
        dataclasses.replace(motor, base_load_W=-2.5)
    with pytest.raises(InputError, match="source"):
        MotorSpec(source=3)


def test_dict_round_trip_and_toml_table():
    motor = MotorSpec(gear_ratio=227.0, no_load_current_A=0.05, source="bench test 2024")
    data = motor.to_dict()
    assert set(data) == {f.name for f in dataclasses.fields(MotorSpec)}
    assert MotorSpec.from_dict(data) == motor
    toml_text = "[motor]\n" + "\n".join(
        f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {v!r}" for k, v in data.items())
    assert MotorSpec.from_dict(tomllib.loads(toml_text)["motor"]) == motor


def test_from_dict_keeps_defaults_and_reports_errors_with_where():
    assert MotorSpec.from_dict({}) == MotorSpec()
    partial = MotorSpec.from_dict({"base_load_W": 3.0}, where="rover.toml [motor]")
    assert partial.base_load_W == 3.0 and partial.gear_ratio == MotorSpec().gear_ratio
    assert "rover.toml [motor]" in partial.source  # an override is not the cited default
    with pytest.raises(InputError, match=r"rover.toml \[motor\].*unknown key.*gear_ration"):
        MotorSpec.from_dict({"gear_ration": 100.0}, where="rover.toml [motor]")
    with pytest.raises(InputError, match=r"rover.toml \[motor\].*driver_efficiency"):
        MotorSpec.from_dict({"driver_efficiency": 1.2}, where="rover.toml [motor]")
    with pytest.raises(InputError, match="rover.toml"):
        MotorSpec.from_dict(3.0, where="rover.toml")


# --- array helpers ----------------------------------------------------------------------------------


def test_array_helpers_agree_with_the_kernel():
    rng = np.random.default_rng(7)
    motor = MotorSpec()
    tau = rng.uniform(-0.5, 0.5, (200, 4))
    omega = rng.uniform(-1.0, 1.0, (200, 4))
    tau[::9, 1] = 0.0
    omega[::7, 2] = 0.0
    per_wheel = np.array([[motor_supply_power(t, w, *motor.params())[0] for t, w in zip(tr, wr)]
                          for tr, wr in zip(tau, omega)])
    np.testing.assert_allclose(wheel_supply_power(motor, tau, omega), per_wheel, rtol=1e-12, atol=1e-15)
    total = total_supply_power(motor, tau, omega)
    assert total.shape == (200,)
    np.testing.assert_allclose(total, per_wheel.sum(axis=1) + motor.base_load_W, rtol=1e-12)
    np.testing.assert_allclose(total_supply_current(motor, tau, omega), total / 12.0, rtol=1e-15)
    mech = np.array([[mechanical_power(t, w) for t, w in zip(tr, wr)] for tr, wr in zip(tau, omega)])
    np.testing.assert_allclose(total_mechanical_power(tau, omega), mech.sum(axis=1), rtol=1e-15)
    # a standing, idle rover draws the base load only
    assert total_supply_power(motor, np.zeros(4), np.zeros(4)) == motor.base_load_W
