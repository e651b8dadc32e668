"""Rover dynamics on sand: the whole time loop, compiled (SPEC §5, §6).

State (world frame I, SPEC §1): CoM position (x, y, z) [m], heading theta [rad], their rates,
and the spin angle of each wheel. Roll and pitch are static (solved once, SPEC §5). Wheels are
indexed 0 FL, 1 FR, 2 RL, 3 RR; left wheels (0, 2) use the left-hand mesh, right wheels (1, 3)
its mirror image.

One step, in order (``run_rover``): the sand on the wheels at the current pose; the motor
powers from the raw drive torques; the end tests; a sample; the low-pass on the wrench; the
semi-implicit Euler update (velocities first, then positions with the new velocities), or, when
chosen (SET_INTEGRATOR), the linearly implicit one with the wrench's velocity sensitivity.
"""

import math

import numpy as np

from .jit import jit, jit_inline
from .motor import mechanical_power, motor_supply_power
from .wrench import wheel_wrench

GRAVITY_M_S2 = 9.81

# status codes of a run (the upper layer maps them to text)
STATUS_RUNNING = -1
STATUS_OK = 0
STATUS_NON_FINITE = 1
STATUS_SUNK = 2
STATUS_CHATTER = 3
STATUS_DOMAIN = 4
STATUS_SPEED = 5
STATUS_PRUNED = 6

#: Sampled columns (the upper layer names them); per-wheel blocks are 4 wide, FL FR RL RR.
SAMPLE_COLUMNS = (
    ["time_s", "x_m", "y_m", "z_m", "heading_rad", "vx_m_s", "vy_m_s", "vz_m_s", "yaw_rate_rad_s"]
    + [f"{w}_force_{a}_N" for a in "xyz" for w in ("fl", "fr", "rl", "rr")]
    + [f"{w}_drive_torque_Nm" for w in ("fl", "fr", "rl", "rr")]
    + [f"{w}_current_A" for w in ("fl", "fr", "rl", "rr")]
    + ["mech_power_W", "elec_power_W"]
)
N_SAMPLE_COLUMNS = len(SAMPLE_COLUMNS)

# layout of the scalar results array
RESULT_STATUS = 0
RESULT_STEPS = 1
RESULT_TIME = 2
RESULT_E_MECH = 3
RESULT_E_ELEC = 4
RESULT_SAMPLES = 5
RESULT_EVALUATED = 6  # triangles whose stress was evaluated, summed over wheels and steps
RESULT_SIZE = 7

# layout of the settings array
SET_DT = 0
SET_T_MAX = 1
SET_MASS = 2
SET_IZZ = 3
SET_FILTER_TAU = 4  # 0: raw contact
SET_ARC_RADIUS = 5
SET_SECTOR = 6
SET_STOP_AT_SECTOR = 7
SET_SAMPLE_EVERY = 8
SET_SURFACE_Z = 9
SET_DYN = 10
SET_CHATTER_AFTER = 11
SET_CHATTER_LIMIT = 12
SET_DOMAIN = 13
SET_REST_HOLD = 14  # 0: off; else the speed [m/s] below which a rover with still wheels is held
SET_PRUNE_SSE = 15  # 0: off; else the sum of squared arc distances [m^2] that proves infeasible
SET_INTEGRATOR = 16  # INTEGRATOR_SEMI_IMPLICIT or INTEGRATOR_LINEARLY_IMPLICIT
SET_JACOBIAN_EVERY = 17  # linearly implicit: steps between refreshes of the velocity sensitivity
SETTINGS_SIZE = 18

# integrators (SET_INTEGRATOR)
INTEGRATOR_SEMI_IMPLICIT = 0
INTEGRATOR_LINEARLY_IMPLICIT = 1
#: Forward-difference steps of the wrench's velocity sensitivity: 1 mm/s in each chassis
#: velocity, 10 mrad/s in the yaw rate (1.5 mm/s at the wheels). The resistive forces are a
#: sum of direction-dependent triangle forces with switches (an element sinking or lifting), so
#: the difference quotient depends on the step: on G3 at 3 s (coarse wheel) dF_z/dv_z came out
#: -1,500 N s/m with 1e-6 and 1e-5 m/s, -3,800 with 1e-4, -2,600 with 1e-3, -2,100 with 1e-2.
#: The step is chosen by measurement (coarse wheel, G3 at 5 ms against 0.25 ms, full Jacobian):
#: with 1e-4 m/s eps_RMS was off by 1.6 %, with 1e-3 by 0.17 %.
JACOBIAN_DV_M_S = 1e-3
JACOBIAN_DOMEGA_RAD_S = 1e-2


@jit_inline
def rot_z(angle, out):
    c = math.cos(angle)
    s = math.sin(angle)
    out[0, 0] = c
    out[0, 1] = -s
    out[0, 2] = 0.0
    out[1, 0] = s
    out[1, 1] = c
    out[1, 2] = 0.0
    out[2, 0] = 0.0
    out[2, 1] = 0.0
    out[2, 2] = 1.0


@jit_inline
def rot_y(angle, out):
    c = math.cos(angle)
    s = math.sin(angle)
    out[0, 0] = c
    out[0, 1] = 0.0
    out[0, 2] = s
    out[1, 0] = 0.0
    out[1, 1] = 1.0
    out[1, 2] = 0.0
    out[2, 0] = -s
    out[2, 1] = 0.0
    out[2, 2] = c


@jit_inline
def matmul3(a, b, out):
    """out = a b for 3 x 3 matrices, without allocating."""
    for r in range(3):
        for c in range(3):
            out[r, c] = a[r, 0] * b[0, c] + a[r, 1] * b[1, c] + a[r, 2] * b[2, c]


@jit_inline
def new_wheel_scratch():
    """Work buffers of :func:`sand_on_wheels`: three rotations, three vectors, one wrench."""
    return (np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3), np.empty(3), np.empty(3),
            np.empty(6))


@jit
def sand_on_wheels(left, right, state, R_body, B_wheel_centre, B_R_steer, wheel_speed, spin, surface_z, model,
                   params, dyn, force_w, drive, scratch):
    """Step 1 (SPEC §4, §5): the wrench of the sand on each wheel at the current pose.

    The mesh of wheel i is turned by R_body R_z(delta_i) R_y(phi_i); its centre moves with
    v_c = v + omega z x r and turns with Omega = phi_dot axle + omega z. Writes each wheel's
    world-frame force into force_w (4, 3) [N] and its drive torque -(M . axle) into drive (4,)
    [N m]; returns the total sand force (3) [N], the yaw torque about the CoM [N m]
    (r x F plus each wheel's own moment about its centre) and the number of triangles whose
    stress was evaluated on the four wheels. ``scratch`` is
    :func:`new_wheel_scratch`'s buffers, allocated once per run rather than every step.
    """
    R_frame, R_spin, R_wheel, centre, v_centre, w_wheel, out = scratch
    x, y, z, vx, vy, vz, omega = state[0], state[1], state[2], state[4], state[5], state[6], state[7]
    fx_tot = fy_tot = fz_tot = tz_tot = 0.0
    evaluated = 0
    for i in range(4):
        matmul3(R_body, B_R_steer[i], R_frame)
        rot_y(spin[i], R_spin)
        matmul3(R_frame, R_spin, R_wheel)
        rx = R_body[0, 0] * B_wheel_centre[i, 0] + R_body[0, 1] * B_wheel_centre[i, 1] + R_body[0, 2] * B_wheel_centre[i, 2]
        ry = R_body[1, 0] * B_wheel_centre[i, 0] + R_body[1, 1] * B_wheel_centre[i, 1] + R_body[1, 2] * B_wheel_centre[i, 2]
        rz = R_body[2, 0] * B_wheel_centre[i, 0] + R_body[2, 1] * B_wheel_centre[i, 1] + R_body[2, 2] * B_wheel_centre[i, 2]
        centre[0] = x + rx
        centre[1] = y + ry
        centre[2] = z + rz
        # roll and pitch are static: only the yaw rate moves the wheel centre relative to the CoM
        v_centre[0] = vx - omega * ry
        v_centre[1] = vy + omega * rx
        v_centre[2] = vz
        w_wheel[0] = R_frame[0, 1] * wheel_speed[i]
        w_wheel[1] = R_frame[1, 1] * wheel_speed[i]
        w_wheel[2] = R_frame[2, 1] * wheel_speed[i] + omega
        if i % 2 == 0:
            evaluated += wheel_wrench(*left, R_wheel, centre, v_centre, w_wheel, surface_z, model, params, dyn, out,
                                      True)
        else:
            evaluated += wheel_wrench(*right, R_wheel, centre, v_centre, w_wheel, surface_z, model, params, dyn, out,
                                      True)
        force_w[i, 0] = out[0]
        force_w[i, 1] = out[1]
        force_w[i, 2] = out[2]
        fx_tot += out[0]
        fy_tot += out[1]
        fz_tot += out[2]
        tz_tot += rx * out[1] - ry * out[0] + out[5]
        drive[i] = -(out[3] * R_frame[0, 1] + out[4] * R_frame[1, 1] + out[5] * R_frame[2, 1])
    return fx_tot, fy_tot, fz_tot, tz_tot, evaluated


@jit_inline
def motor_powers(drive, wheel_speed, motor, current):
    """Mechanical power sum max(tau_i omega_i, 0) and supply power sum P_i + P_base [W] of
    the drive (SPEC §6), from the raw drive torques; writes the motor currents [A]."""
    p_mech = 0.0
    p_elec = motor[6]
    for i in range(4):
        p_mech += mechanical_power(drive[i], wheel_speed[i])
        p_supply, current[i] = motor_supply_power(drive[i], wheel_speed[i], motor[0], motor[1], motor[2], motor[3],
                                                  motor[4], motor[5])
        p_elec += p_supply
    return p_mech, p_elec


@jit_inline
def failure(state, start, R_body, B_wheel_centre, wrench_sum, surface_z, domain):
    """SPEC §5: a non-finite state, leaving the domain, absurd speed or a wheel centre below
    the surface ends the run; returns the status (STATUS_RUNNING if none)."""
    if not (math.isfinite(wrench_sum) and math.isfinite(state.sum())):
        return STATUS_NON_FINITE
    if (state[0] - start[0]) ** 2 + (state[1] - start[1]) ** 2 > domain * domain:
        return STATUS_DOMAIN
    if abs(state[4]) + abs(state[5]) + abs(state[6]) > 5.0 or abs(state[7]) > 50.0:
        return STATUS_SPEED
    for i in range(4):
        cz = state[2] + R_body[2, 0] * B_wheel_centre[i, 0] + R_body[2, 1] * B_wheel_centre[i, 1] + R_body[2, 2] * B_wheel_centre[i, 2]
        if cz < surface_z:
            return STATUS_SUNK
    return STATUS_RUNNING


@jit_inline
def arc_distance(x, y, radius, sector):
    """Distance [m] from (x, y) to the continuous reference arc (SPEC §7): centre (0, R),
    points (R sin s, R - R cos s) for s in [0, sector]. No sampled arc point is nearer, so
    this bounds the distance that epsilon_RMS uses from below."""
    s = math.atan2(x, radius - y)
    if 0.0 <= s <= sector:
        return abs(math.hypot(x, y - radius) - radius)
    d_start = math.hypot(x, y)
    d_end = math.hypot(x - radius * math.sin(sector), y - radius + radius * math.cos(sector))
    return min(d_start, d_end)


@jit_inline
def write_sample(row, t, state, R_body, force_w, drive, current, p_mech, p_elec):
    """One row of SAMPLE_COLUMNS: the state, body-frame wheel forces R_body^T F, drive
    torques, motor currents and the two powers at time t."""
    row[0] = t
    for a in range(8):
        row[1 + a] = state[a]
    for i in range(4):
        for a in range(3):
            row[9 + 4 * a + i] = R_body[0, a] * force_w[i, 0] + R_body[1, a] * force_w[i, 1] + R_body[2, a] * force_w[i, 2]
        row[21 + i] = drive[i]
        row[25 + i] = current[i]
    row[29] = p_mech
    row[30] = p_elec


@jit_inline
def parked(state, wheel_speed, reach_m, hold_speed):
    """Rest hold, SPEC §4 step 2 made static: is the rover parked on the sand? True when every
    wheel is commanded still and no point of the chassis within ``reach_m`` of the CoM moves
    faster than ``hold_speed`` [m/s] (0 switches the hold off).

    Resistive-force theory describes sand that yields and flows under a moving element; it has
    no static strength. At rest it returns the stresses of an element pressing straight down
    (SPEC §4 step 2), whose horizontal parts (a lug face inclined to the axle pushes sideways
    and forwards as it sinks) have nothing to balance them: a parked rover creeps and sinks
    without end, and micrometre motions flip every element between sinking and lifting, so the
    vertical force chatters. Sand at rest is a rigid-plastic solid: it carries any load inside
    its yield limit. The hold stands in for that (Karnopp's stick phase of dry friction): while
    parked, the horizontal motion and the yaw are held, and so is the vertical motion as long
    as the sand's force at rest carries the weight; if it does not, the rover sinks under the
    resistive forces until it does. A turning wheel never triggers the hold, so no driving run
    is changed by it.
    """
    if hold_speed <= 0.0:
        return False
    for i in range(4):
        if wheel_speed[i] != 0.0:
            return False
    speed = math.sqrt(state[4] * state[4] + state[5] * state[5] + state[6] * state[6])
    return speed + abs(state[7]) * reach_m < hold_speed


@jit_inline
def hold_and_advance(state, dt, hold_horizontal, hold_vertical):
    """The end of either integrator step (SPEC §5): the rest hold's flags (see :func:`parked`)
    keep the horizontal velocity and yaw rate, and the vertical velocity, at zero; then the
    positions advance with the new velocities."""
    if hold_horizontal:
        state[4] = 0.0
        state[5] = 0.0
        state[7] = 0.0
    if hold_vertical:
        state[6] = 0.0
    for a in range(4):
        state[a] += state[4 + a] * dt


@jit_inline
def semi_implicit_euler(state, wrench, mass, izz, dt, hold_horizontal, hold_vertical):
    """SPEC §5: velocities from the accelerations a = F/m + g, omega_dot = tau_z/I_zz first,
    then positions from the new velocities. The hold flags (see :func:`parked`) keep the
    horizontal velocity and yaw rate, and the vertical velocity, at zero."""
    state[4] += wrench[0] / mass * dt
    state[5] += wrench[1] / mass * dt
    state[6] += (wrench[2] / mass - GRAVITY_M_S2) * dt
    state[7] += wrench[3] / izz * dt
    hold_and_advance(state, dt, hold_horizontal, hold_vertical)


@jit
def wrench_damping(left, right, state, R_body, B_wheel_centre, B_R_steer, wheel_speed, spin, surface_z, model,
                   params, dyn, wrench0, damping, probe, force_w, drive, scratch):
    """The diagonal of the sand wrench's velocity Jacobian, d(F_x, F_y, F_z, tau_z) /
    d(v_x, v_y, v_z, omega), on all four wheels at the current pose (SPEC §5 "Step size"), by
    forward differences from ``wrench0`` (4,), the wrench at ``state``: four more calls of
    :func:`sand_on_wheels`. Writes damping (4,) [N s/m, N s/m, N s/m, N m s], each clipped at 0
    from above; probe (8,), force_w (4, 3) and drive (4,) are work buffers.

    Quasi-static resistive forces depend on the direction of each element's velocity, so the
    wrench is a steep function of the chassis velocity (SPEC: dF_z/dv_z about -550 N s/m per
    wheel; measured on G3 for the whole rover: dF_x/dv_x -1,400 to -2,300 N s/m, dF_y/dv_y
    -1,500 to -2,900, dF_z/dv_z -1,200 to -3,800, dtau_z/domega -30 to -70 N m s); that is what
    :func:`linearly_implicit_euler` carries. Only the
    diagonal, and only its damping part: the off-diagonal terms (dF_z/dv_x up to +1,900 N s/m)
    and a positive diagonal term (a rover starting from rest: every element turns from pressing
    straight down to moving) made the full Jacobian's step fail at 10 ms (speed beyond sense on
    the first step), while with a non-positive diagonal M - dt J is always invertible and no
    velocity change exceeds the explicit one.
    """
    for j in range(4):
        probe[:] = state
        h = JACOBIAN_DOMEGA_RAD_S if j == 3 else JACOBIAN_DV_M_S
        probe[4 + j] += h
        fx, fy, fz, tz, _ = sand_on_wheels(left, right, probe, R_body, B_wheel_centre, B_R_steer, wheel_speed, spin,
                                           surface_z, model, params, dyn, force_w, drive, scratch)
        f_j = fx if j == 0 else (fy if j == 1 else (fz if j == 2 else tz))
        damping[j] = min(0.0, (f_j - wrench0[j]) / h)


@jit_inline
def linearly_implicit_euler(state, wrench, damping, mass, izz, dt, hold_horizontal, hold_vertical):
    """SPEC §5 "Step size": one linearly implicit Euler step of the chassis velocity
    u = (v_x, v_y, v_z, omega), the sand wrench linearised about the current velocity with the
    diagonal sensitivity D = diag(dF/du) <= 0 of :func:`wrench_damping`,

        (M - dt D) (u_n - u_(n-1)) = dt (F + M g),   M = diag(m, m, m, I_zz),

    then positions from the new velocities, as in :func:`semi_implicit_euler` (with D = 0 the
    same update in exact arithmetic, though not bit for bit: the operations are ordered apart). As in implicit-damping integrators, the damping-like contact
    sensitivity that an explicit update cannot carry beyond dt = 2 m / |D| (3 ms vertically)
    then damps instead of chattering. The hold flags act as in :func:`semi_implicit_euler`.
    """
    state[4] += wrench[0] * dt / (mass - dt * damping[0])
    state[5] += wrench[1] * dt / (mass - dt * damping[1])
    state[6] += (wrench[2] - mass * GRAVITY_M_S2) * dt / (mass - dt * damping[2])
    state[7] += wrench[3] * dt / (izz - dt * damping[3])
    hold_and_advance(state, dt, hold_horizontal, hold_vertical)


@jit
def run_rover(
    left, right, B_wheel_centre, B_R_steer, wheel_speed, tilt, state0, settings, model, params, motor,
    samples, result,
):
    """Integrate the rover from ``state0`` until the sector is swept, T_max, or a failure.

    left, right: binned-mesh argument tuples of the left-hand wheel and its mirror image
    (``PreparedWheel.kernel_mesh_args()``); B_wheel_centre (4, 3) wheel centres relative to
    the CoM in the body frame (steering offset applied) [m]; B_R_steer (4, 3, 3) wheel frame ->
    body rotations R_z(delta_i); wheel_speed (4,) prescribed spin rates [rad/s] (positive
    rolls forward); tilt (3, 3) the static pitch/roll rotation; state0 (8,) x, y, z, theta,
    vx, vy, vz, omega; settings (SETTINGS_SIZE,) see SET_*; model, params the force model;
    motor (7,) gear ratio, gearbox efficiency, k_t [N m/A], R_w [ohm], I_0 [A], driver
    efficiency, base load [W]. Writes samples (n, N_SAMPLE_COLUMNS) and result (RESULT_SIZE,).
    """
    dt = settings[SET_DT]
    mass = settings[SET_MASS]
    arc_r = settings[SET_ARC_RADIUS]
    stop_at_sector = settings[SET_STOP_AT_SECTOR] > 0.5
    sample_every = int(settings[SET_SAMPLE_EVERY])
    # one-pole low-pass on the sand wrench (F_x, F_y, F_z, tau_z): a = dt / (tau + dt)
    tau_f = settings[SET_FILTER_TAU]
    blend = 1.0 if tau_f <= 0.0 else dt / (tau_f + dt)
    max_steps = int(math.ceil(settings[SET_T_MAX] / dt - 1e-9))
    implicit = settings[SET_INTEGRATOR] == INTEGRATOR_LINEARLY_IMPLICIT
    jacobian_every = max(1, int(settings[SET_JACOBIAN_EVERY]))
    damping = np.zeros(4)
    probe = np.empty(8)
    probe_force_w = np.empty((4, 3))
    probe_drive = np.empty(4)
    reach = 0.0
    for i in range(4):
        reach = max(reach, math.sqrt(B_wheel_centre[i, 0] ** 2 + B_wheel_centre[i, 1] ** 2))
    state = state0.copy()
    start = state0[:2].copy()
    spin = np.zeros(4)
    R_heading = np.empty((3, 3))
    R_body = np.empty((3, 3))
    scratch = new_wheel_scratch()
    force_w = np.zeros((4, 3))
    drive = np.zeros(4)
    current = np.zeros(4)
    raw = np.zeros(4)
    filt = np.zeros(4)
    e_mech = e_elec = 0.0
    sse = 0.0
    prune_sse = settings[SET_PRUNE_SSE]
    fz_prev = mass * GRAVITY_M_S2
    chatter_ms = 0.0
    n_samples = 0
    evaluated = 0
    step = 0
    t = 0.0
    while True:
        rot_z(state[3], R_heading)
        matmul3(R_heading, tilt, R_body)
        # 1. the sand on each wheel at the current pose
        raw[0], raw[1], raw[2], raw[3], n_eval = sand_on_wheels(left, right, state, R_body, B_wheel_centre,
                                                                B_R_steer, wheel_speed, spin,
                                                                settings[SET_SURFACE_Z], model, params,
                                                                settings[SET_DYN], force_w, drive, scratch)
        evaluated += n_eval
        # 2. what the motors deliver and draw, from the raw (unfiltered) torques
        p_mech, p_elec = motor_powers(drive, wheel_speed, motor, current)
        # 3. is the run over? failures, chatter (SPEC §5: exponentially weighted rms of the
        #    step-to-step change of the vertical sand force, 0.2 s, judged after a while),
        #    sector swept, T_max
        status = failure(state, start, R_body, B_wheel_centre, raw.sum(), settings[SET_SURFACE_Z],
                         settings[SET_DOMAIN])
        dfz = raw[2] - fz_prev
        fz_prev = raw[2]
        chatter_ms += dt / (0.2 + dt) * (dfz * dfz - chatter_ms)
        if (status == STATUS_RUNNING and t > settings[SET_CHATTER_AFTER]
                and math.sqrt(chatter_ms) > settings[SET_CHATTER_LIMIT]):
            status = STATUS_CHATTER
        if status == STATUS_RUNNING:
            if stop_at_sector and step > 0 and math.atan2(state[0], arc_r - state[1]) >= settings[SET_SECTOR]:
                status = STATUS_OK
            elif step >= max_steps:
                status = STATUS_OK
        # 4. sample the state at time t (always the last one); pruning: with at most
        #    M_max samples (simulate.max_samples), eps_RMS^2 >= (partial sum of squared arc distances)
        #    / M_max, so once that sum passes eps_acc^2 M_max the run cannot be accurate enough
        if (step % sample_every == 0 or status != STATUS_RUNNING) and n_samples < samples.shape[0]:
            write_sample(samples[n_samples], t, state, R_body, force_w, drive, current, p_mech, p_elec)
            n_samples += 1
            d = arc_distance(state[0], state[1], arc_r, settings[SET_SECTOR])
            sse += d * d
            if status == STATUS_RUNNING and prune_sse > 0.0 and sse > prune_sse:
                status = STATUS_PRUNED
        if status != STATUS_RUNNING:
            break
        # 5. the dynamics see the low-passed wrench, started from the first raw one (the weight
        #    at equilibrium, nothing for a rover dropped from above)
        if step == 0:
            filt[:] = raw
        for a in range(4):
            filt[a] += blend * (raw[a] - filt[a])
        e_mech += p_mech * dt
        e_elec += p_elec * dt
        # 6. semi-implicit Euler, or the linearly implicit one with the velocity sensitivity (a
        #    parked rover is held by the sand's static strength, vertically while the raw force at
        #    rest carries the weight); the wheels turn at their speeds
        hold = parked(state, wheel_speed, reach, settings[SET_REST_HOLD])
        if implicit:
            if step % jacobian_every == 0:
                wrench_damping(left, right, state, R_body, B_wheel_centre, B_R_steer, wheel_speed, spin,
                               settings[SET_SURFACE_Z], model, params, settings[SET_DYN], raw, damping, probe,
                               probe_force_w, probe_drive, scratch)
            linearly_implicit_euler(state, filt, damping, mass, settings[SET_IZZ], dt, hold,
                                    hold and raw[2] >= mass * GRAVITY_M_S2)
        else:
            semi_implicit_euler(state, filt, mass, settings[SET_IZZ], dt, hold,
                                hold and raw[2] >= mass * GRAVITY_M_S2)
        for i in range(4):
            spin[i] += wheel_speed[i] * dt
        step += 1
        t = step * dt
    result[RESULT_STATUS] = status
    result[RESULT_STEPS] = step
    result[RESULT_TIME] = t
    result[RESULT_E_MECH] = e_mech
    result[RESULT_E_ELEC] = e_elec
    result[RESULT_SAMPLES] = n_samples
    result[RESULT_EVALUATED] = evaluated
    return status
