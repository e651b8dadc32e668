"""The time loop of one run, compiled (SPEC §5–§7): :func:`run_rover`.

Each pass of the loop takes one :func:`~.rover.rover_step` from state n, then judges state n
with what the step reported about it (its wrench, per-wheel outputs and powers) before it
takes state n + 1, in this order:

1. the stop rules (:func:`failure`, :func:`chatter_mean_square`, the sector and T_max),
   SPEC §5 and §7; their limits are the named constants below;
2. a sample of state n (every ``sample_every`` steps and always the last), and pruning;
3. if the run goes on: the energy sums E_mech, E_elec over the step (SPEC §6), then state
   n + 1. The step a run ends on is computed and dropped: its state is never sampled (with
   the linearly implicit integrator that dropped step may include a refresh of the velocity
   sensitivity, four wrench evaluations that change nothing).

The loop's own settings are the named record :class:`RunRules`; the run's facts come back as a
:class:`RunResult`, the trajectory in ``samples`` (columns :data:`SAMPLE_COLUMNS`).
"""

import math
from collections import namedtuple

from .arc import arc_distance_m, swept_angle_rad
from .constants import GRAVITY_M_S2
from .jit import jit, jit_inline
from .rover import new_step_buffers, rover_step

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
#: energy_elec_J [J] (SPEC §6), samples written, and the triangles whose stress was evaluated,
#: summed over wheels and steps (the wrench of the last state included).
RunResult = namedtuple("RunResult", ("status", "steps", "time_s", "energy_mech_J", "energy_elec_J", "samples",
                                     "evaluated"))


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
def write_sample(row, t, state, buffers, mech_power_W, elec_power_W):
    """One row of SAMPLE_COLUMNS at time t: the state, the body-frame wheel forces
    I_R_B^T I_force, the drive torques, the motor currents and the two powers."""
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
    row[_COL_MECH] = mech_power_W
    row[_COL_ELEC] = elec_power_W


@jit
def run_rover(state0, wheels, chassis, drive, sand, settings, rules, samples):
    """Integrate the rover from ``state0`` (a ``rover.RoverState``) until the sector is swept,
    T_max, or a failure; returns a :class:`RunResult` and writes samples (n, N_SAMPLE_COLUMNS).

    wheels, chassis, drive, sand, settings: the records of :func:`~.rover.rover_step`; rules the
    loop's :class:`RunRules`. Pruning: with at most M_max samples (``simulate.max_samples``),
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
    while True:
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
            write_sample(samples[n_samples], t, state, buffers, out.mech_power_W, out.elec_power_W)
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
        state = out.state
        step += 1
        t = step * dt
    return RunResult(status, step, t, e_mech, e_elec, n_samples, evaluated)
