"""Rover dynamics on sand: the whole time loop, compiled (SPEC §5, §6).

State (world frame I, SPEC §1): CoM position (x, y, z) [m], heading theta [rad], their rates,
and the spin angle of each wheel. Roll and pitch are static (solved once, SPEC §5). Wheels are
indexed 0 FL, 1 FR, 2 RL, 3 RR; left wheels (0, 2) use the left-hand mesh, right wheels (1, 3)
its mirror image.

One step, in order:
    1. sand wrench of each wheel at the current pose (kernels.wrench, mesh turned by spin,
       steering and heading; element velocities include the yaw rate);
    2. body force and yaw torque (SPEC §5), optionally through a one-pole low-pass;
    3. drive torques and the energies of the step (unfiltered, SPEC §5/§6);
    4. semi-implicit Euler: velocities first, then positions with the new velocities.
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
RESULT_SIZE = 6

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
SETTINGS_SIZE = 14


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
    efficiency, base load [W]. Writes samples (n, N_SAMPLE_COLUMNS) and
    result (RESULT_SIZE,).
    """
    dt = settings[SET_DT]
    t_max = settings[SET_T_MAX]
    mass = settings[SET_MASS]
    izz = settings[SET_IZZ]
    tau_f = settings[SET_FILTER_TAU]
    arc_r = settings[SET_ARC_RADIUS]
    sector = settings[SET_SECTOR]
    stop_at_sector = settings[SET_STOP_AT_SECTOR] > 0.5
    sample_every = int(settings[SET_SAMPLE_EVERY])
    surface_z = settings[SET_SURFACE_Z]
    dyn = settings[SET_DYN]
    chatter_after = settings[SET_CHATTER_AFTER]
    chatter_limit = settings[SET_CHATTER_LIMIT]
    domain = settings[SET_DOMAIN]
    # one-pole low-pass on the sand wrench (F_x, F_y, F_z, tau_z): a = dt / (tau + dt)
    blend = 1.0 if tau_f <= 0.0 else dt / (tau_f + dt)
    gear, eta_g, k_t, r_w, i_0, eta_d, p_base = motor[0], motor[1], motor[2], motor[3], motor[4], motor[5], motor[6]

    x, y, z, theta = state0[0], state0[1], state0[2], state0[3]
    vx, vy, vz, omega = state0[4], state0[5], state0[6], state0[7]
    x0, y0 = x, y
    spin = np.zeros(4)
    R_heading = np.empty((3, 3))
    R_body = np.empty((3, 3))
    R_wheel = np.empty((3, 3))
    R_spin = np.empty((3, 3))
    R_frame = np.empty((3, 3))
    centre = np.empty(3)
    v_centre = np.empty(3)
    w_wheel = np.empty(3)
    out = np.zeros(6)
    force_w = np.zeros((4, 3))
    drive = np.zeros(4)
    current = np.zeros(4)
    filt = np.zeros(4)
    e_mech = 0.0
    e_elec = 0.0
    fz_prev = mass * GRAVITY_M_S2
    chatter_ms = 0.0
    status = STATUS_RUNNING
    n_samples = 0
    max_samples = samples.shape[0]
    max_steps = int(math.ceil(t_max / dt - 1e-9))
    step = 0
    t = 0.0
    while True:
        # --- 1. wheel wrenches at the current pose
        rot_z(theta, R_heading)
        matmul3(R_heading, tilt, R_body)
        fx_tot = fy_tot = fz_tot = tz_tot = 0.0
        p_mech = 0.0
        p_elec = p_base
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
            # v_c = v_CoM + omega z x r (roll and pitch are static)
            v_centre[0] = vx - omega * ry
            v_centre[1] = vy + omega * rx
            v_centre[2] = vz
            # Omega = spin about the axle (wheel frame y) + yaw rate
            w_wheel[0] = R_frame[0, 1] * wheel_speed[i]
            w_wheel[1] = R_frame[1, 1] * wheel_speed[i]
            w_wheel[2] = R_frame[2, 1] * wheel_speed[i] + omega
            if i % 2 == 0:
                wheel_wrench(*left, R_wheel, centre, v_centre, w_wheel, surface_z, model, params, dyn, out, True)
            else:
                wheel_wrench(*right, R_wheel, centre, v_centre, w_wheel, surface_z, model, params, dyn, out, True)
            force_w[i, 0] = out[0]
            force_w[i, 1] = out[1]
            force_w[i, 2] = out[2]
            fx_tot += out[0]
            fy_tot += out[1]
            fz_tot += out[2]
            # yaw torque about the CoM: r x F plus the wheel's own moment about its centre
            tz_tot += rx * out[1] - ry * out[0] + out[5]
            # drive torque = -(moment . axle) (SPEC §4 step 5)
            tau = -(out[3] * R_frame[0, 1] + out[4] * R_frame[1, 1] + out[5] * R_frame[2, 1])
            drive[i] = tau
            p_mech += mechanical_power(tau, wheel_speed[i])
            p_supply, i_motor = motor_supply_power(tau, wheel_speed[i], gear, eta_g, k_t, r_w, i_0, eta_d)
            p_elec += p_supply
            current[i] = i_motor
        # --- checks of the state reached (before it is used further)
        if not (math.isfinite(fx_tot + fy_tot + fz_tot + tz_tot) and math.isfinite(x + y + z + theta)
                and math.isfinite(vx + vy + vz + omega)):
            status = STATUS_NON_FINITE
        elif (x - x0) ** 2 + (y - y0) ** 2 > domain * domain:
            status = STATUS_DOMAIN
        elif abs(vx) + abs(vy) + abs(vz) > 5.0 or abs(omega) > 50.0:
            status = STATUS_SPEED
        if status == STATUS_RUNNING:
            for i in range(4):
                cz = z + R_body[2, 0] * B_wheel_centre[i, 0] + R_body[2, 1] * B_wheel_centre[i, 1] + R_body[2, 2] * B_wheel_centre[i, 2]
                if cz < surface_z:
                    status = STATUS_SUNK
        # chatter detector (SPEC §5): exponentially weighted rms of the step-to-step change of
        # the total vertical sand force, time constant 0.2 s, judged after chatter_after
        dfz = fz_tot - fz_prev
        fz_prev = fz_tot
        k = dt / (0.2 + dt)
        chatter_ms += k * (dfz * dfz - chatter_ms)
        if status == STATUS_RUNNING and t > chatter_after and math.sqrt(chatter_ms) > chatter_limit:
            status = STATUS_CHATTER
        # --- stop? (the state at time t is the last one when it is)
        if status == STATUS_RUNNING:
            if stop_at_sector and step > 0 and math.atan2(x, arc_r - y) >= sector:
                status = STATUS_OK
            elif step >= max_steps:
                status = STATUS_OK
        # --- sample the state and forces at time t, always including the last state
        if (step % sample_every == 0 or status != STATUS_RUNNING) and n_samples < max_samples:
            row = samples[n_samples]
            row[0] = t
            row[1] = x
            row[2] = y
            row[3] = z
            row[4] = theta
            row[5] = vx
            row[6] = vy
            row[7] = vz
            row[8] = omega
            for i in range(4):
                # body-frame force: R_body^T F
                for a in range(3):
                    row[9 + 4 * a + i] = R_body[0, a] * force_w[i, 0] + R_body[1, a] * force_w[i, 1] + R_body[2, a] * force_w[i, 2]
                row[21 + i] = drive[i]
                row[25 + i] = current[i]
            row[29] = p_mech
            row[30] = p_elec
            n_samples += 1
        if status != STATUS_RUNNING:
            break
        # --- 2. body force and yaw torque through the low-pass (energy uses the raw torques)
        if step == 0:
            # the filter starts from the first raw wrench: at equilibrium that is the weight,
            # for a rover dropped from above it is nothing
            filt[0], filt[1], filt[2], filt[3] = fx_tot, fy_tot, fz_tot, tz_tot
        filt[0] += blend * (fx_tot - filt[0])
        filt[1] += blend * (fy_tot - filt[1])
        filt[2] += blend * (fz_tot - filt[2])
        filt[3] += blend * (tz_tot - filt[3])
        # --- 3. energy of the step
        e_mech += p_mech * dt
        e_elec += p_elec * dt
        # --- 4. semi-implicit Euler
        vx += filt[0] / mass * dt
        vy += filt[1] / mass * dt
        vz += (filt[2] / mass - GRAVITY_M_S2) * dt
        omega += filt[3] / izz * dt
        x += vx * dt
        y += vy * dt
        z += vz * dt
        theta += omega * dt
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
    return status
