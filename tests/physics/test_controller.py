"""The arc controller in the loop (issue 16): what the feedback does to the rover, that its
actuators stay inside their limits, that the hold is a zero-order hold at the control rate, that
a run with feedback is reproducible, and that open loop is what it was.

Runs use a coarse spiral wheel and a few seconds of driving, so the file takes seconds once the
loop is compiled.
"""

import dataclasses
import math

import numpy as np
import pytest

from sandsteer.errors import InputError
from sandsteer.geometry.wheels import SpiralWheel
from sandsteer.kernels import control as kc
from sandsteer.rover.controller import ControllerSpec
from sandsteer.rover.simulate import Command, SimulationSettings, prepare_wheels, simulate
from sandsteer.rover.spec import RoverSpec
from sandsteer.task import ArcTask
from sandsteer.terrain.media import PRESETS

ROVER = RoverSpec(wheel=SpiralWheel(segment_mm=4.0, slices=4))
SAND = PRESETS["quartz_sand"]
G3 = Command((7.0, 12.0), (6.0, 7.2, 4.8, 7.2))


@pytest.fixture(scope="module")
def wheels():
    return prepare_wheels(ROVER)


def run(wheels, command=G3, radius=0.6, controller="arc", duration=4.0, rover=ROVER, **settings):
    return simulate(rover, SAND, command, ArcTask(radius),
                    SimulationSettings(duration_s=duration, controller=controller, **settings), wheels=wheels)


# --- the law, as a kernel ------------------------------------------------------------------


def _params(**overrides):
    p = ControllerSpec().kernel_params(ROVER, 0.6, (0.0, 0.0), 0.002, True)
    return p._replace(**overrides)


def test_on_the_arc_at_its_yaw_rate_the_law_asks_for_nothing():
    """A rover on the arc, moving along its tangent at speed v and turning at v / R, has no
    cross-track, course or yaw-rate error: no steering correction, no speed difference."""
    p = _params()
    for s in (0.0, 0.4, 1.2):
        x, y = 0.6 * math.sin(s), 0.6 - 0.6 * math.cos(s)
        v = 0.04
        delta, d_omega = kc.arc_feedback(x, y, s, v * math.cos(s), v * math.sin(s), v / 0.6, p)
        assert abs(delta) < 1e-12 and abs(d_omega) < 1e-12


def test_outside_the_arc_it_steers_and_turns_left_inside_right():
    p = _params()
    out = kc.arc_feedback(0.0, -0.01, 0.0, 0.04, 0.0, 0.04 / 0.6, p)
    inside = kc.arc_feedback(0.0, 0.01, 0.0, 0.04, 0.0, 0.04 / 0.6, p)
    assert out[0] > 0 and out[1] > 0  # steer left, and a yaw-rate error that speeds the right wheels up
    assert inside[0] < 0 and inside[1] < 0
    # Stanley's cross-track term at the start (v = 0): atan(k e / v_soft)
    delta, _ = kc.arc_feedback(0.0, -0.01, 0.0, 0.0, 0.0, 0.0, p)
    assert delta == pytest.approx(math.atan(p.k_cross_1_s * 0.01 / p.soft_speed_m_s), rel=1e-9, abs=1e-6)


def test_the_steering_limits_range_first_then_rate():
    rng = np.random.default_rng(3)
    limit, step = math.radians(15.0), math.radians(1.2)
    for _ in range(2000):
        prev = rng.uniform(-limit, limit)
        wanted = rng.uniform(-3.0, 3.0)
        new = kc.new_steer_rad(wanted, prev, step, limit)
        assert -limit <= new <= limit
        assert abs(new - prev) <= step * (1 + 1e-12)
        target = min(limit, max(-limit, wanted))
        if abs(target - prev) <= step:
            assert new == pytest.approx(target, abs=1e-15)


# --- the rover under feedback --------------------------------------------------------------


def test_a_straight_command_stays_straight_under_feedback(wheels):
    """On a 20 m arc (within 0.3 mm of a straight line over the few cm driven), the symmetric
    straight command stays on the line with the feedback on, and a command that veers (FR and
    RR 10 % fast) is held near it where open loop turns off it."""
    def off_line(traj):
        return np.abs(np.hypot(traj["x_m"], traj["y_m"] - 20.0) - 20.0)

    straight = Command((0.0, 0.0), (6.0, 6.0, 6.0, 6.0))
    r = run(wheels, straight, radius=20.0, duration=3.0, stop_at_sector=False).trajectory
    swept = np.arctan2(r["x_m"], 20.0 - r["y_m"])  # the tangent's heading, 3 mrad at the end
    assert off_line(r).max() < 3e-4 and np.abs(r["heading_rad"] - swept).max() < 3e-3
    assert np.abs(np.column_stack([r["steer_fl_rad"], r["steer_fr_rad"]])).max() < math.radians(0.5)
    veer = Command((0.0, 0.0), (6.0, 6.6, 6.0, 6.6))
    closed = run(wheels, veer, radius=20.0, duration=3.0, stop_at_sector=False).trajectory
    open_ = run(wheels, veer, radius=20.0, duration=3.0, stop_at_sector=False, controller="none").trajectory
    def heading_off(traj):
        return abs(traj["heading_rad"][-1] - np.arctan2(traj["x_m"][-1], 20.0 - traj["y_m"][-1]))

    assert heading_off(open_) > 0.01  # open loop turns off the line (12 mrad in 3 s, 0.23 mm off it)
    assert heading_off(closed) < 0.3 * heading_off(open_)  # measured 2.3 mrad
    assert off_line(closed)[-1] < 0.3 * off_line(open_)[-1]  # measured 0.03 mm


def test_steering_never_leaves_its_range_or_rate_and_the_hold_is_a_zero_order_hold(wheels):
    """Sampled at every step: the steering angles stay within +-15 deg and move by at most
    rate x T_c per update, and every command (two angles, four speeds) changes only at steps
    that are multiples of T_c / dt."""
    spec = ControllerSpec(k_cross_per_s=20.0, steer_rate_deg_per_s=30.0, rate_hz=25.0)
    rover = dataclasses.replace(ROVER, controller=spec)
    # a straight command on a tight arc: the steering runs to its stop
    straight = Command((0.0, 0.0), (6.0, 6.0, 6.0, 6.0))
    dt = SimulationSettings.dt_s  # the default step, sampled at every step
    r = run(wheels, straight, radius=0.3, rover=rover, duration=3.5, sample_hz=1.0 / dt).trajectory
    steer = np.column_stack([r["steer_fl_rad"], r["steer_fr_rad"]])
    limit = math.radians(15.0)
    assert np.abs(steer).max() <= limit
    assert np.isclose(np.abs(steer).max(), limit)  # the stop is reached
    period = round(1.0 / (25.0 * dt))  # 25 Hz: 8 steps at 5 ms
    assert np.abs(np.diff(steer, axis=0)).max() <= math.radians(30.0) * period * dt * (1 + 1e-12)
    commands = np.column_stack([steer] + [r[f"{w}_speed_cmd_rad_s"] for w in ("fl", "fr", "rl", "rr")])
    steps = np.rint(r["time_s"] / dt).astype(int)
    changed = np.any(np.diff(commands, axis=0) != 0.0, axis=1)
    assert changed.any()
    assert np.all(steps[1:][changed] % period == 0)
    # and at (nearly) every instant before the steering reaches its stop something changes: the
    # hold is not slower than asked
    at_stop = np.argmax(np.isclose(np.abs(steer).max(axis=1), limit))
    instants = (steps[1:] % period == 0) & (np.arange(1, len(steps)) <= at_stop)
    assert instants.sum() > 50
    assert changed[instants].mean() > 0.9


def test_feedback_is_bit_identical_run_to_run(wheels):
    a = run(wheels, duration=2.0)
    b = run(wheels, duration=2.0)
    for name in ("x_m", "y_m", "heading_rad", "steer_fl_rad", "fr_speed_cmd_rad_s", "elec_power_W"):
        assert np.array_equal(a.trajectory[name], b.trajectory[name])
    assert a.summary["energy_elec_J"] == b.summary["energy_elec_J"]


def test_servo_energy_is_booked_closed_loop_and_nothing_changes_open_loop(wheels):
    """Closed loop: the servos' work is positive, in E_mech, and in E_elec divided by the servo
    efficiency. Open loop: zero servo energy, steering and speeds at the command throughout,
    and the run is the same bit for bit whatever the gains (they are not read)."""
    closed = run(wheels, duration=2.0).summary
    assert closed["energy_servo_J"] > 0
    assert closed["energy_servo_elec_J"] == pytest.approx(closed["energy_servo_J"] / ControllerSpec().servo_efficiency)
    open_ = run(wheels, controller="none", duration=2.0)
    assert open_.summary["energy_servo_J"] == 0.0
    t = open_.trajectory
    assert np.all(t["steer_fl_rad"] == math.radians(7.0)) and np.all(t["steer_fr_rad"] == math.radians(12.0))
    assert np.all(t["rl_speed_cmd_rad_s"] == t["rl_omega_rad_s"])
    other = dataclasses.replace(ROVER, controller=ControllerSpec(k_yaw_per_s=9.0, k_cross_per_s=7.0, rate_hz=7.0))
    again = run(wheels, controller="none", duration=2.0, rover=other)
    assert np.array_equal(again.trajectory["x_m"], t["x_m"]) and again.summary["energy_elec_J"] == \
        open_.summary["energy_elec_J"]


def test_a_control_period_that_is_not_whole_steps_is_refused(wheels):
    rover = dataclasses.replace(ROVER, controller=ControllerSpec(rate_hz=30.0))  # 33.3 ms at 5 ms
    with pytest.raises(InputError, match="control period of 33.3333 ms, not a whole number of 5 ms time steps"):
        run(wheels, rover=rover, duration=1.0)
    run(wheels, rover=rover, duration=0.01, controller="none")  # open loop reads no rate
