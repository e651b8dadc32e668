"""The time loop of one run, compiled (SPEC §5–§7): :func:`run_rover`.

Each pass of the loop takes one :func:`~.rover.rover_step` from state n, then judges state n
with what the step reported about it (its wrench, per-wheel outputs and powers) before it
takes state n + 1, in this order:

1. the stop rules (:func:`failure`, :func:`chatter_mean_square`, the sector and T_max),
   SPEC §5 and §7; their limits are the named constants below;
2. a sample of state n (every ``sample_every`` steps and always the last), and pruning;
3. if the run goes on: the energy sums E_mech, E_elec over the step (SPEC §6), then state
   n + 1.

With the controller on (``control.ControllerParams.enabled``), a control instant n first sets
the commands from state n (``control.arc_feedback``, the steering range and rate limits) and
they are held until the next instant (zero-order hold); the servos' work for the steering
step at that instant is booked with the energy of step n (issue 16 part 5). Open loop takes
none of these branches: its arithmetic is the same as before the controller existed. The step a run ends on is computed and dropped: its state is never sampled (with
   the linearly implicit integrator that dropped step may include a refresh of the velocity
   sensitivity, its probes' wrench evaluations that change nothing).

The loop's own settings are the named record :class:`RunRules`; the run's facts come back as a
:class:`RunResult`, the trajectory in ``samples`` (columns :data:`SAMPLE_COLUMNS`).
"""

import math
from collections import namedtuple

import numpy as np

from .arc import arc_distance_m, swept_angle_rad
from .constants import GRAVITY_M_S2
from .control import (arc_feedback, control_instant, max_steer_step_rad, new_steer_rad, pivot_moment_Nm, servo_work_J,
                      speed_difference, steer_wheel)
from .jit import jit, jit_inline
from .rover import Chassis, Drive, new_step_buffers, rover_step

# status codes of a run (the upper layer maps them to text)
STATUS_RUNNING = -1
STATUS_OK = 0
STATUS_NON_FINITE = 1
STATUS_SUNK = 2
STATUS_CHATTER = 3
STATUS_DOMAIN = 4
STATUS_SPEED = 5
STATUS_PRUNED = 6

#: "Speed beyond sense" (status STATUS_SPEED): the run fails when |v_x| + |v_y| + |v_z| of the
#: CoM exceeds this [m/s]. SPEC §5 asks that a run never return silent garbage but gives no
#: number; this one came with the first time loop (commit f604c3a) without a measurement. It
#: lies above anything a command can drive: the fastest wheel speed a command may ask for
#: (limits.MAX_WHEEL_RPM, 600 RPM) moves the default 0.06 m wheel's rim at 3.8 m/s, the study
#: drives at 4 cm/s.
SPEED_LIMIT_M_S = 5.0
#: The same for the yaw rate |omega| [rad/s] (same origin): two wheels 0.2 m apart at +-3.8 m/s
#: turn the rover at 38 rad/s.
YAW_RATE_LIMIT_RAD_S = 50.0
#: Time constant [s] of the chatter detector's exponentially weighted mean square of the
#: step-to-step change of the vertical sand force. SPEC §5 names the detector ("step-to-step
#: rms of the total vertical force above 10 % of m g after the first 2 s"; those two numbers
#: are SimulationSettings.chatter_fraction and chatter_after_s) but no averaging time; 0.2 s
#: came with the first time loop (commit f604c3a): 100 steps at 2 ms, shorter than the 2 s the
#: detector waits and long enough that a single step's jump does not trip it.
CHATTER_WINDOW_S = 0.2
#: Slack of the step count N = ceil(T_max / dt - slack): a T_max that is a whole number of
#: steps, computed in floating point, must not gain a step from round-off.
STEP_COUNT_SLACK = 1e-9

#: Sampled columns (the upper layer names them); per-wheel blocks are 4 wide, FL FR RL RR.
SAMPLE_COLUMNS = (
    ["time_s", "x_m", "y_m", "z_m", "heading_rad", "vx_m_s", "vy_m_s", "vz_m_s", "yaw_rate_rad_s"]
    + [f"{w}_force_{a}_N" for a in "xyz" for w in ("fl", "fr", "rl", "rr")]
    + [f"{w}_drive_torque_Nm" for w in ("fl", "fr", "rl", "rr")]
    + [f"{w}_current_A" for w in ("fl", "fr", "rl", "rr")]
    + ["mech_power_W", "elec_power_W"]
    + ["steer_fl_rad", "steer_fr_rad"]
    + [f"{w}_speed_cmd_rad_s" for w in ("fl", "fr", "rl", "rr")]
    + [f"{w}_spin_rad" for w in ("fl", "fr", "rl", "rr")]
)
N_SAMPLE_COLUMNS = len(SAMPLE_COLUMNS)
# first column of each block of a sample row
_COL_TIME = SAMPLE_COLUMNS.index("time_s")
_COL_STATE = SAMPLE_COLUMNS.index("x_m")
_COL_FORCE = SAMPLE_COLUMNS.index("fl_force_x_N")
_COL_DRIVE = SAMPLE_COLUMNS.index("fl_drive_torque_Nm")
_COL_CURRENT = SAMPLE_COLUMNS.index("fl_current_A")
_COL_MECH = SAMPLE_COLUMNS.index("mech_power_W")
_COL_ELEC = SAMPLE_COLUMNS.index("elec_power_W")
_COL_STEER = SAMPLE_COLUMNS.index("steer_fl_rad")
_COL_SPEED = SAMPLE_COLUMNS.index("fl_speed_cmd_rad_s")
_COL_SPIN = SAMPLE_COLUMNS.index("fl_spin_rad")

#: The loop's settings: t_max_s T_max [s]; sample_every the steps between samples;
#: stop_at_sector ends the run once the sector is swept (SPEC §7); arc_radius_m and
#: arc_sector_rad the reference arc (``arc``); chatter_after_s and chatter_limit_N the chatter
#: rule (SPEC §5: judged after that time, against that rms [N]); domain_m the radius of the
#: simulated domain about the start [m]; prune_sse_m2 the sum of squared arc distances [m^2]
#: that proves a run too inaccurate (0: no pruning; see ``rover.simulate``).
RunRules = namedtuple(
    "RunRules",
    ("t_max_s", "sample_every", "stop_at_sector", "arc_radius_m", "arc_sector_rad", "chatter_after_s",
     "chatter_limit_N", "domain_m", "prune_sse_m2"),
)
#: The facts of a run: status (STATUS_*), steps taken, time_s reached [s], energy_mech_J and
#: energy_elec_J [J] (SPEC §6; with the controller on, the steering servos' share included),
#: samples written, the triangles whose stress was evaluated, summed over wheels and steps (the
#: wrench of the last state included), and energy_servo_J the servos' mechanical work [J] (0
#: open loop).
RunResult = namedtuple("RunResult", ("status", "steps", "time_s", "energy_mech_J", "energy_elec_J", "samples",
                                     "evaluated", "energy_servo_J"))


@jit
def step_count(t_max_s, dt_s):
    """The most steps a run of T_max = t_max_s [s] takes at dt_s [s]: N = ceil(T_max / dt)
    (less :data:`STEP_COUNT_SLACK`)."""
    return int(math.ceil(t_max_s / dt_s - STEP_COUNT_SLACK))


@jit_inline
def failure(state, start_x_m, start_y_m, I_R_B, B_wheel_centre_m, raw_wrench, surface_z_m, domain_m):
    """SPEC §5: a non-finite state or wrench, leaving the domain (domain_m [m] about the start),
    a speed beyond sense (:data:`SPEED_LIMIT_M_S`, :data:`YAW_RATE_LIMIT_RAD_S`) or a wheel
    centre below the surface ends the run; returns the status (STATUS_RUNNING if none)."""
    s = state
    wrench_sum = 0.0 + raw_wrench[0] + raw_wrench[1] + raw_wrench[2] + raw_wrench[3]
    state_sum = 0.0 + s.x_m + s.y_m + s.z_m + s.heading_rad + s.vx_m_s + s.vy_m_s + s.vz_m_s + s.yaw_rate_rad_s
    if not (math.isfinite(wrench_sum) and math.isfinite(state_sum)):
        return STATUS_NON_FINITE
    if (s.x_m - start_x_m) ** 2 + (s.y_m - start_y_m) ** 2 > domain_m * domain_m:
        return STATUS_DOMAIN
    if abs(s.vx_m_s) + abs(s.vy_m_s) + abs(s.vz_m_s) > SPEED_LIMIT_M_S or abs(s.yaw_rate_rad_s) > YAW_RATE_LIMIT_RAD_S:
        return STATUS_SPEED
    for i in range(4):
        cz = (s.z_m + I_R_B[2, 0] * B_wheel_centre_m[i, 0] + I_R_B[2, 1] * B_wheel_centre_m[i, 1]
              + I_R_B[2, 2] * B_wheel_centre_m[i, 2])
        if cz < surface_z_m:
            return STATUS_SUNK
    return STATUS_RUNNING


@jit_inline
def chatter_mean_square(mean_square, dfz_N, dt_s):
    """The chatter detector's mean square [N^2] (SPEC §5) after one more step-to-step change
    dfz_N [N] of the vertical sand force: an exponential average of time constant
    :data:`CHATTER_WINDOW_S`."""
    return mean_square + dt_s / (CHATTER_WINDOW_S + dt_s) * (dfz_N * dfz_N - mean_square)


@jit_inline
def write_sample(row, t, state, buffers, mech_power_W, elec_power_W, steer_rad, wheel_speed_rad_s):
    """One row of SAMPLE_COLUMNS at time t: the state, the body-frame wheel forces
    I_R_B^T I_force, the drive torques, the motor currents, the two powers, the steering
    angles steer_rad (2,) and wheel speeds wheel_speed_rad_s (4,) commanded, and the spins."""
    b = buffers
    row[_COL_TIME] = t
    row[_COL_STATE + 0] = state.x_m
    row[_COL_STATE + 1] = state.y_m
    row[_COL_STATE + 2] = state.z_m
    row[_COL_STATE + 3] = state.heading_rad
    row[_COL_STATE + 4] = state.vx_m_s
    row[_COL_STATE + 5] = state.vy_m_s
    row[_COL_STATE + 6] = state.vz_m_s
    row[_COL_STATE + 7] = state.yaw_rate_rad_s
    for i in range(4):
        for a in range(3):
            row[_COL_FORCE + 4 * a + i] = (b.I_R_B[0, a] * b.I_force_N[i, 0] + b.I_R_B[1, a] * b.I_force_N[i, 1]
                                           + b.I_R_B[2, a] * b.I_force_N[i, 2])
        row[_COL_DRIVE + i] = b.drive_torque_Nm[i]
        row[_COL_CURRENT + i] = b.current_A[i]
        row[_COL_SPEED + i] = wheel_speed_rad_s[i]
        row[_COL_SPIN + i] = state.spin_rad[i]
    row[_COL_MECH] = mech_power_W
    row[_COL_ELEC] = elec_power_W
    row[_COL_STEER] = steer_rad[0]
    row[_COL_STEER + 1] = steer_rad[1]


@jit
def run_rover(state0, wheels, chassis, drive, sand, settings, rules, control, samples):
    """Integrate the rover from ``state0`` (a ``rover.RoverState``) until the sector is swept,
    T_max, or a failure; returns a :class:`RunResult` and writes samples (n, N_SAMPLE_COLUMNS).

    wheels, chassis, drive, sand, settings: the records of :func:`~.rover.rover_step`; rules the
    loop's :class:`RunRules`; control a ``control.ControllerParams`` (disabled: open loop, the
    records are used as given; enabled: the loop steers and drives copies of the chassis and
    drive arrays, never the caller's). Pruning: with at most M_max samples (``simulate.max_samples``),
    eps_RMS^2 >= (partial sum of squared distances to the continuous arc) / M_max, so once that
    sum passes rules.prune_sse_m2 = eps_acc^2 M_max the run cannot be accurate enough.
    """
    dt = settings.dt_s
    max_steps = step_count(rules.t_max_s, dt)
    buffers = new_step_buffers()
    raw = buffers.raw_wrench
    state = state0
    e_mech = e_elec = 0.0
    sse = 0.0
    fz_prev = chassis.mass_kg * GRAVITY_M_S2
    chatter_ms = 0.0
    n_samples = 0
    evaluated = 0
    step = 0
    t = 0.0
    # the commands the actuators hold: the feed-forward, then (closed loop) the controller's
    steer = np.empty(2)
    steer[0] = control.feedforward_steer_rad[0]
    steer[1] = control.feedforward_steer_rad[1]
    steer_step = np.zeros(2)
    speed_delta = np.zeros(1)  # the yaw-rate integral's state [rad/s]
    feedforward_speed = drive.wheel_speed_rad_s
    e_servo = 0.0
    if control.enabled:
        chassis = Chassis(chassis.mass_kg, chassis.yaw_inertia_kg_m2, chassis.B_wheel_centre_m.copy(),
                          chassis.B_R_W.copy(), chassis.H_R_B, chassis.hold_reach_m)
        drive = Drive(feedforward_speed.copy(), drive.motor)
    max_step = max_steer_step_rad(control, dt)
    while True:
        if control.enabled and control_instant(step, control.period_steps):
            set_commands(state, control, steer, steer_step, speed_delta, max_step, feedforward_speed, chassis, drive,
                         dt)
        out = rover_step(step, state, wheels, chassis, drive, sand, settings, buffers)
        evaluated += out.evaluated
        # 1. is the run over? failures, chatter (judged after a while), sector swept, T_max
        status = failure(state, state0.x_m, state0.y_m, buffers.I_R_B, chassis.B_wheel_centre_m, raw,
                         sand.surface_z_m, rules.domain_m)
        chatter_ms = chatter_mean_square(chatter_ms, raw[2] - fz_prev, dt)
        fz_prev = raw[2]
        if status == STATUS_RUNNING and t > rules.chatter_after_s and math.sqrt(chatter_ms) > rules.chatter_limit_N:
            status = STATUS_CHATTER
        if status == STATUS_RUNNING:
            if (rules.stop_at_sector and step > 0
                    and swept_angle_rad(state.x_m, state.y_m, rules.arc_radius_m) >= rules.arc_sector_rad):
                status = STATUS_OK
            elif step >= max_steps:
                status = STATUS_OK
        # 2. sample the state at time t (always the last one), and pruning
        if (step % rules.sample_every == 0 or status != STATUS_RUNNING) and n_samples < samples.shape[0]:
            write_sample(samples[n_samples], t, state, buffers, out.mech_power_W, out.elec_power_W, steer,
                         drive.wheel_speed_rad_s)
            n_samples += 1
            d = arc_distance_m(state.x_m, state.y_m, rules.arc_radius_m, rules.arc_sector_rad)
            sse += d * d
            if status == STATUS_RUNNING and rules.prune_sse_m2 > 0.0 and sse > rules.prune_sse_m2:
                status = STATUS_PRUNED
        if status != STATUS_RUNNING:
            break
        # 3. the energy over the step, then the next state
        e_mech += out.mech_power_W * dt
        e_elec += out.elec_power_W * dt
        if control.enabled and control_instant(step, control.period_steps):
            work = servo_work_at(buffers, chassis, control, steer_step)
            e_servo += work
            e_mech += work
            e_elec += work / control.servo_efficiency
        state = out.state
        step += 1
        t = step * dt
    return RunResult(status, step, t, e_mech, e_elec, n_samples, evaluated, e_servo)


@jit_inline
def set_commands(state, control, steer, steer_step, speed_delta, max_step, feedforward_speed, chassis, drive, dt_s):
    """A control instant (issue 16): the feedback at ``state`` (``control.arc_feedback``)
    around the feed-forward, the steering limited in range and rate (``control.new_steer_rad``)
    and written into the chassis arrays; steer (2,) the held angles [rad], steer_step (2,)
    their change at this instant [rad] and speed_delta (1,) the yaw-rate integral [rad/s]
    (``control.speed_difference``), updated in place, as are the drive's wheel speeds."""
    delta_fb, yaw_error = arc_feedback(state.x_m, state.y_m, state.heading_rad, state.vx_m_s, state.vy_m_s,
                                       state.yaw_rate_rad_s, control)
    speed_delta[0] = speed_difference(speed_delta[0], yaw_error, feedforward_speed[0], control, dt_s)
    d_omega = speed_delta[0]
    for j in range(2):
        new = new_steer_rad(control.feedforward_steer_rad[j] + delta_fb, steer[j], max_step, control.steer_limit_rad)
        steer_step[j] = new - steer[j]
        steer[j] = new
        steer_wheel(j, new, control, chassis.B_wheel_centre_m, chassis.B_R_W)
    speed = drive.wheel_speed_rad_s
    # left wheels (FL, RL) slower and right wheels (FR, RR) faster to turn further left
    speed[0] = feedforward_speed[0] - d_omega
    speed[1] = feedforward_speed[1] + d_omega
    speed[2] = feedforward_speed[2] - d_omega
    speed[3] = feedforward_speed[3] + d_omega


@jit_inline
def servo_work_at(buffers, chassis, control, steer_step):
    """The steering servos' work [J] for the steps steer_step (2,) [rad] taken at this instant,
    against the sand's pivot moments at the pose the step's wrench was evaluated at."""
    b = buffers
    work = 0.0
    for j in range(2):
        if steer_step[j] == 0.0:
            continue
        # lever from the pivot to the wheel centre, in B then in I
        lx = chassis.B_wheel_centre_m[j, 0] - control.B_pivot_m[j, 0]
        ly = chassis.B_wheel_centre_m[j, 1] - control.B_pivot_m[j, 1]
        lz = chassis.B_wheel_centre_m[j, 2] - control.B_pivot_m[j, 2]
        I_lx = b.I_R_B[0, 0] * lx + b.I_R_B[0, 1] * ly + b.I_R_B[0, 2] * lz
        I_ly = b.I_R_B[1, 0] * lx + b.I_R_B[1, 1] * ly + b.I_R_B[1, 2] * lz
        work += servo_work_J(pivot_moment_Nm(b.I_force_N[j], b.moment_z_Nm[j], I_lx, I_ly), steer_step[j])
    return work
