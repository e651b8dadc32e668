"""One step of the rover on sand, compiled (SPEC §5, §6): :func:`rover_step`.

Frames (SPEC §1): I the world frame (Z up), B the chassis body frame at the CoM, W_i the frame
of wheel i (x_w rolling direction, y_w the axle), H the heading frame (I turned by the heading
about Z; B is H tilted by the static pitch and roll). A name's prefix is the frame a vector or
rotation is expressed in: ``I_force_N`` a force in I, ``B_wheel_centre_m`` a position in B,
``I_R_B`` the rotation that takes B coordinates to I ones. Wheels are indexed 0 FL, 1 FR, 2 RL,
3 RR; the left wheels (0, 2) use the left-hand mesh, the right ones (1, 3) its mirror image.

The step, in order, one call per physical effect (:func:`rover_step`):

1. wheel wrenches (SPEC §4, §5): :func:`sand_on_wheels`, the sand on each wheel at the pose;
2. motors (SPEC §6): ``motor.drive_powers``, from the raw drive torques;
3. contact treatment (SPEC §5 "Stiffness warning"): :func:`low_pass`, the one-pole low-pass on
   the sand wrench that the dynamics see (a blend of 1 is the raw contact);
4. integrator (SPEC §5): the rest hold (:func:`parked`), then :func:`semi_implicit_euler`, or
   :func:`linearly_implicit_euler` with the velocity sensitivity of :func:`wrench_damping`
   refreshed every ``jacobian_every`` steps; both end in :func:`hold_and_advance`.

The time loop that calls it, with sampling, the stop rules, pruning and the energy sums, is
:func:`sandsteer.kernels.run.run_rover`.

Records (namedtuples, which Numba compiles to plain structs): :class:`RoverState` the state of
SPEC §1, immutable (a step builds a new one); :class:`Chassis`, :class:`Drive`, :class:`Sand`,
:class:`StepSettings` and the mesh pair :class:`Wheels` what stays fixed over a run;
:class:`StepBuffers` the arrays a step writes in place (its per-wheel outputs, the filter's and
the integrator's memory, work space), made once per run by :func:`new_step_buffers`.
"""

import math
from collections import namedtuple

import numpy as np

from .constants import GRAVITY_M_S2
from .jit import jit, jit_inline
from .motor import drive_powers
from .wrench import wheel_wrench

#: The state of SPEC §1, all in the world frame I: CoM position x, y, z [m], heading theta
#: [rad], their rates vx, vy, vz [m/s] and omega [rad/s], and spin_rad, a 4-tuple of the wheels'
#: spin angles phi_i about +y_w [rad] (positive rolls forward). Roll and pitch are static
#: (solved once, SPEC §5) and live in :class:`Chassis`.
RoverState = namedtuple(
    "RoverState",
    ("x_m", "y_m", "z_m", "heading_rad", "vx_m_s", "vy_m_s", "vz_m_s", "yaw_rate_rad_s", "spin_rad"),
)
#: The rigid chassis: mass [kg], yaw inertia I_zz [kg m^2] about the CoM, B_wheel_centre_m (4, 3)
#: the wheel centres relative to the CoM in B (steering offset applied) [m], B_R_W (4, 3, 3)
#: the rotations R_z(delta_i) from each wheel frame W_i to B, H_R_B (3, 3) the static pitch and
#: roll (B to H), and hold_reach_m the largest horizontal distance of a wheel centre from the
#: CoM [m] (:func:`hold_reach_m`; the rest hold's lever for the yaw rate).
Chassis = namedtuple("Chassis", ("mass_kg", "yaw_inertia_kg_m2", "B_wheel_centre_m", "B_R_W", "H_R_B", "hold_reach_m"))
#: The drive: wheel_speed_rad_s (4,) the prescribed spin rates [rad/s] (SPEC §6), and motor a
#: ``motor.MotorParams``.
Drive = namedtuple("Drive", ("wheel_speed_rad_s", "motor"))
#: The sand: surface_z_m the flat surface's height [m], model and params the force model (see
#: ``stress``), dyn_coef lambda rho_c of the dynamic term [kg/m^3] (0: off; SPEC §4.3).
Sand = namedtuple("Sand", ("surface_z_m", "model", "params", "dyn_coef"))
#: The binned-mesh argument tuples (``PreparedWheel.kernel_mesh_args()``) of the left-hand wheel
#: and of its mirror image, and probe_left, probe_right the pair the velocity sensitivity's
#: probes evaluate (:func:`wrench_damping`): the same tuples, or a coarser mesh of the same
#: wheel (``StepSettings.probe_apart`` says which).
Wheels = namedtuple("Wheels", ("left", "right", "probe_left", "probe_right"))
#: How a step integrates: dt_s [s]; contact_filter_s the low-pass time constant [s] (0: raw
#: contact); integrator INTEGRATOR_SEMI_IMPLICIT or INTEGRATOR_LINEARLY_IMPLICIT;
#: jacobian_every (>= 1) the steps between refreshes of the velocity sensitivity (linearly
#: implicit only); rest_hold_m_s the rest hold's speed [m/s] (0: off; :func:`parked`);
#: probe_apart True when the probes' meshes (``Wheels.probe_left``, ``probe_right``) are not
#: the run's, so that the probes difference against a wrench of their own mesh.
StepSettings = namedtuple("StepSettings", ("dt_s", "contact_filter_s", "integrator", "jacobian_every", "rest_hold_m_s",
                                           "probe_apart"))
#: What a step reports besides the new state: the mechanical and supply power of the drive at
#: the step's start [W] and the number of triangles whose stress was evaluated on the four
#: wheels. Its per-wheel outputs are in :class:`StepBuffers`.
StepOutput = namedtuple("StepOutput", ("state", "mech_power_W", "elec_power_W", "evaluated"))
#: Arrays a step writes, all for the pose at the step's start: I_R_H (3, 3) the heading
#: rotation and I_R_B (3, 3) the body's; I_force_N (4, 3) each wheel's sand force in I [N];
#: drive_torque_Nm (4,) the torque each motor applies, -(M . y_w) [N m]; current_A (4,) the
#: motor currents [A]; moment_z_Nm (4,) the z part (in I) of each wheel's sand moment about its
#: centre [N m] (the steering servos' load, ``control.pivot_moment_Nm``); raw_wrench (4,) the
#: sand's F_x, F_y, F_z [N] in I and yaw torque tau_z about the CoM [N m]. Memory carried from step to step: contact_wrench (4,) the low-passed
#: wrench the dynamics see, damping (4,) the velocity sensitivity of the linearly implicit
#: integrator. Work space: probe_I_force_N, probe_drive_torque_Nm, probe_moment_z_Nm (for
#: :func:`wrench_damping`)
#: and wheel_scratch (:func:`new_wheel_scratch`).
StepBuffers = namedtuple(
    "StepBuffers",
    ("I_R_H", "I_R_B", "I_force_N", "drive_torque_Nm", "current_A", "moment_z_Nm", "raw_wrench", "contact_wrench",
     "damping", "probe_I_force_N", "probe_drive_torque_Nm", "probe_moment_z_Nm", "wheel_scratch"),
)

# integrators (StepSettings.integrator)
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
#: Wrench evaluations of one refresh of the sensitivity (:func:`wrench_damping`): one forward
#: step each for v_x and v_z, two (central) each for v_y and omega.
JACOBIAN_PROBES = 6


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
def new_step_buffers():
    """The :class:`StepBuffers` of one run: outputs and memory zeroed, work space allocated."""
    return StepBuffers(np.empty((3, 3)), np.empty((3, 3)), np.zeros((4, 3)), np.zeros(4), np.zeros(4), np.zeros(4),
                       np.zeros(4), np.zeros(4), np.zeros(4), np.empty((4, 3)), np.empty(4), np.empty(4),
                       new_wheel_scratch())


@jit
def hold_reach_m(B_wheel_centre_m):
    """The largest horizontal distance [m] of a wheel centre, B_wheel_centre_m (4, 3) [m], from
    the CoM: the lever that turns the yaw rate into a speed in :func:`parked`."""
    reach = 0.0
    for i in range(4):
        reach = max(reach, math.sqrt(B_wheel_centre_m[i, 0] ** 2 + B_wheel_centre_m[i, 1] ** 2))
    return reach


@jit
def lowest_heights_m(points, rows):
    """(n,) the lowest height of ``points`` (k, 3) [m] along each column of rows (3, n) [-]:
    out[j] = min_i points[i] . rows[:, j], NaN where a column is not finite. The sinkage of a
    wheel turned through n poses, from its hull points and the z row of each pose's rotation
    (``rover.simulate.wheel_states``): a loop on one core, where a matrix product would hand the
    k x n products to the BLAS threads, which on a machine whose cores are all busy (a sweep's
    workers) took tens of milliseconds instead of one."""
    n = rows.shape[1]
    out = np.full(n, np.inf)
    for i in range(points.shape[0]):
        px = points[i, 0]
        py = points[i, 1]
        pz = points[i, 2]
        for j in range(n):
            h = px * rows[0, j] + py * rows[1, j] + pz * rows[2, j]
            if h < out[j]:
                out[j] = h
    for j in range(n):
        if not math.isfinite(rows[0, j] + rows[1, j] + rows[2, j]):
            out[j] = np.nan
    return out


@jit_inline
def body_rotation(heading_rad, H_R_B, I_R_H, I_R_B):
    """The chassis attitude (SPEC §5): I_R_B = R_z(theta) H_R_B, the heading over the static
    tilt; writes I_R_H (3, 3) and I_R_B (3, 3)."""
    rot_z(heading_rad, I_R_H)
    matmul3(I_R_H, H_R_B, I_R_B)


@jit_inline
def sand_on_wheels(wheels, chassis, state, I_R_B, wheel_speed_rad_s, sand, I_force_N, drive_torque_Nm, moment_z_Nm,
                   scratch):
    """Effect 1 (SPEC §4, §5): the wrench of the sand on each wheel at the pose of ``state``.

    The mesh of wheel i is turned by I_R_B B_R_W[i] R_y(phi_i); its centre moves with
    v_c = v + omega z x r and turns with Omega = phi_dot y_w + omega z. Writes each wheel's
    force in I into I_force_N (4, 3) [N] and its drive torque -(M . y_w) into drive_torque_Nm
    (4,) [N m], and the z part of its moment about its centre into moment_z_Nm (4,) [N m]; returns the total sand force F_x, F_y, F_z in I [N], the yaw torque tau_z about
    the CoM [N m] (r x F plus each wheel's own moment about its centre) and the number of
    triangles whose stress was evaluated on the four wheels. ``scratch`` is
    :func:`new_wheel_scratch`'s buffers, allocated once per run rather than every step.
    Inlined into its two callers: a real call handed over the four meshes' ~40 arrays and took
    about 1.7 us of the 4 us that a step cost outside the wheel kernel (G3, 5 ms step,
    benchmarks/simulate.py --overhead).
    """
    I_R_W, W_R_spin, I_R_mesh, I_centre, I_v_centre, I_omega_wheel, out = scratch
    B_wheel_centre = chassis.B_wheel_centre_m
    x, y, z = state.x_m, state.y_m, state.z_m
    vx, vy, vz, omega = state.vx_m_s, state.vy_m_s, state.vz_m_s, state.yaw_rate_rad_s
    fx_tot = fy_tot = fz_tot = tz_tot = 0.0
    evaluated = 0
    for i in range(4):
        matmul3(I_R_B, chassis.B_R_W[i], I_R_W)
        rot_y(state.spin_rad[i], W_R_spin)
        matmul3(I_R_W, W_R_spin, I_R_mesh)
        rx = I_R_B[0, 0] * B_wheel_centre[i, 0] + I_R_B[0, 1] * B_wheel_centre[i, 1] + I_R_B[0, 2] * B_wheel_centre[i, 2]
        ry = I_R_B[1, 0] * B_wheel_centre[i, 0] + I_R_B[1, 1] * B_wheel_centre[i, 1] + I_R_B[1, 2] * B_wheel_centre[i, 2]
        rz = I_R_B[2, 0] * B_wheel_centre[i, 0] + I_R_B[2, 1] * B_wheel_centre[i, 1] + I_R_B[2, 2] * B_wheel_centre[i, 2]
        I_centre[0] = x + rx
        I_centre[1] = y + ry
        I_centre[2] = z + rz
        # roll and pitch are static: only the yaw rate moves the wheel centre relative to the CoM
        I_v_centre[0] = vx - omega * ry
        I_v_centre[1] = vy + omega * rx
        I_v_centre[2] = vz
        I_omega_wheel[0] = I_R_W[0, 1] * wheel_speed_rad_s[i]
        I_omega_wheel[1] = I_R_W[1, 1] * wheel_speed_rad_s[i]
        I_omega_wheel[2] = I_R_W[2, 1] * wheel_speed_rad_s[i] + omega
        if i % 2 == 0:
            evaluated += wheel_wrench(*wheels.left, I_R_mesh, I_centre, I_v_centre, I_omega_wheel, sand.surface_z_m,
                                      sand.model, sand.params, sand.dyn_coef, out, True)
        else:
            evaluated += wheel_wrench(*wheels.right, I_R_mesh, I_centre, I_v_centre, I_omega_wheel, sand.surface_z_m,
                                      sand.model, sand.params, sand.dyn_coef, out, True)
        I_force_N[i, 0] = out[0]
        I_force_N[i, 1] = out[1]
        I_force_N[i, 2] = out[2]
        fx_tot += out[0]
        fy_tot += out[1]
        fz_tot += out[2]
        tz_tot += rx * out[1] - ry * out[0] + out[5]
        drive_torque_Nm[i] = -(out[3] * I_R_W[0, 1] + out[4] * I_R_W[1, 1] + out[5] * I_R_W[2, 1])
        moment_z_Nm[i] = out[5]
    return fx_tot, fy_tot, fz_tot, tz_tot, evaluated


@jit_inline
def contact_blend(dt_s, contact_filter_s):
    """The weight a = dt / (tau + dt) of the newest wrench in the one-pole low-pass of time
    constant tau = contact_filter_s [s]; 1 for tau <= 0 (raw contact)."""
    return 1.0 if contact_filter_s <= 0.0 else dt_s / (contact_filter_s + dt_s)


@jit_inline
def low_pass(contact_wrench, raw_wrench, blend, first):
    """Effect 3, the contact treatment (SPEC §5 "Stiffness warning"): the dynamics see the
    low-passed sand wrench (F_x, F_y, F_z, tau_z), contact_wrench (4,) updated in place as
    w += a (raw - w), started on the ``first`` step from the raw wrench (the weight at
    equilibrium, nothing for a rover dropped from above). The energy is taken from the raw
    torques, before this."""
    if first:
        contact_wrench[:] = raw_wrench
    for a in range(4):
        contact_wrench[a] += blend * (raw_wrench[a] - contact_wrench[a])


@jit_inline
def parked(state, wheel_speed_rad_s, reach_m, hold_speed_m_s):
    """Rest hold, SPEC §5 "Rest hold" (SPEC §4 step 2 made static): is the rover parked on the
    sand? True when every wheel is commanded still and no point of the chassis within
    ``reach_m`` of the CoM moves faster than ``hold_speed_m_s`` [m/s] (0 switches the hold off).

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
    if hold_speed_m_s <= 0.0:
        return False
    for i in range(4):
        if wheel_speed_rad_s[i] != 0.0:
            return False
    speed = math.sqrt(state.vx_m_s * state.vx_m_s + state.vy_m_s * state.vy_m_s + state.vz_m_s * state.vz_m_s)
    return speed + abs(state.yaw_rate_rad_s) * reach_m < hold_speed_m_s


@jit_inline
def hold_and_advance(state, vx, vy, vz, omega, dt, wheel_speed_rad_s, hold_horizontal, hold_vertical):
    """The end of either integrator step (SPEC §5): the new velocities vx, vy, vz [m/s] and
    omega [rad/s], with the rest hold's flags (see :func:`parked`) keeping the horizontal
    velocity and yaw rate, and the vertical velocity, at zero; then the positions advance with
    the new velocities and the wheels turn at their prescribed speeds. Returns the new
    :class:`RoverState`."""
    if hold_horizontal:
        vx = 0.0
        vy = 0.0
        omega = 0.0
    if hold_vertical:
        vz = 0.0
    spin = state.spin_rad
    return RoverState(state.x_m + vx * dt, state.y_m + vy * dt, state.z_m + vz * dt, state.heading_rad + omega * dt,
                      vx, vy, vz, omega,
                      (spin[0] + wheel_speed_rad_s[0] * dt, spin[1] + wheel_speed_rad_s[1] * dt,
                       spin[2] + wheel_speed_rad_s[2] * dt, spin[3] + wheel_speed_rad_s[3] * dt))


@jit_inline
def semi_implicit_euler(state, wrench, mass, izz, dt, wheel_speed_rad_s, hold_horizontal, hold_vertical):
    """SPEC §5: velocities from the accelerations a = F/m + g, omega_dot = tau_z/I_zz first,
    then positions from the new velocities (:func:`hold_and_advance`). ``wrench`` (4,) is the
    sand's F_x, F_y, F_z [N] in I and tau_z [N m] as the dynamics see it."""
    vx = state.vx_m_s + wrench[0] / mass * dt
    vy = state.vy_m_s + wrench[1] / mass * dt
    vz = state.vz_m_s + (wrench[2] / mass - GRAVITY_M_S2) * dt
    omega = state.yaw_rate_rad_s + wrench[3] / izz * dt
    return hold_and_advance(state, vx, vy, vz, omega, dt, wheel_speed_rad_s, hold_horizontal, hold_vertical)


@jit_inline
def with_velocity_step(state, j, h):
    """``state`` with its j-th velocity (0 vx, 1 vy, 2 vz, 3 omega) increased by h."""
    return RoverState(state.x_m, state.y_m, state.z_m, state.heading_rad,
                      state.vx_m_s + h if j == 0 else state.vx_m_s,
                      state.vy_m_s + h if j == 1 else state.vy_m_s,
                      state.vz_m_s + h if j == 2 else state.vz_m_s,
                      state.yaw_rate_rad_s + h if j == 3 else state.yaw_rate_rad_s,
                      state.spin_rad)


@jit
def wrench_damping(wheels, chassis, state, I_R_B, wheel_speed_rad_s, sand, wrench0, damping, probe_I_force_N,
                   probe_drive_torque_Nm, probe_moment_z_Nm, scratch, probe_apart):
    """The diagonal of the sand wrench's velocity Jacobian, d(F_x, F_y, F_z, tau_z) /
    d(v_x, v_y, v_z, omega), on all four wheels at the current pose (SPEC §5 "Step size"):
    :data:`JACOBIAN_PROBES` more calls of :func:`sand_on_wheels` on the probe meshes
    (``wheels.probe_left``, ``probe_right``), one more when ``probe_apart`` (they are not the
    run's meshes). Writes damping (4,) [N s/m, N s/m, N s/m, N m s], each clipped at 0 from
    above; probe_I_force_N (4, 3), probe_drive_torque_Nm (4,) and probe_moment_z_Nm (4,) are
    work buffers.

    The linearly implicit step is first-order consistent with any sensitivity; this one only
    has to be close enough to damp the contact stably, so it may come from a coarser mesh of
    the same wheel (measured: G1-G6, a low-speed run and rft3d within SPEC §5 with the wheel at
    a quarter of its triangles, README "Simulating the rover"). A difference must then not mix
    meshes: with ``probe_apart`` the forward differences start from the probe mesh's own wrench
    at ``state``, else from ``wrench0`` (4,), the run's wrench there.

    v_x and v_z by forward differences; v_y and
    omega, which change sign in the mirror image y -> -y, by central differences, so that a
    mirrored run gets the mirrored sensitivity (a forward step would probe +v_y in both, and
    the two runs' paths parted by about 1e-4 of their length in 6 s).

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
    probe = Wheels(wheels.probe_left, wheels.probe_right, wheels.probe_left, wheels.probe_right)
    base_x, base_z = wrench0[0], wrench0[2]
    ahead = 0.0
    # one loop over the evaluations (the base on the probe mesh, then the probes of
    # _PROBE_VELOCITY in order) so that sand_on_wheels, inlined, is compiled once here
    for k in range(JACOBIAN_PROBES + 1):
        if k == 0 and not probe_apart:
            continue
        j = _PROBE_VELOCITY[k]
        h = JACOBIAN_DOMEGA_RAD_S if j == 3 else JACOBIAN_DV_M_S
        at = state if k == 0 else with_velocity_step(state, j, _PROBE_SIGN[k] * h)
        fx, fy, fz, tz, _ = sand_on_wheels(probe, chassis, at, I_R_B, wheel_speed_rad_s, sand, probe_I_force_N,
                                           probe_drive_torque_Nm, probe_moment_z_Nm, scratch)
        if k == 0:
            base_x, base_z = fx, fz
            continue
        value = fx if j == 0 else (fy if j == 1 else (fz if j == 2 else tz))
        if _PROBE_SIGN[k] > 0.0:
            ahead = value
            if j == 0 or j == 2:
                damping[j] = min(0.0, (ahead - (base_x if j == 0 else base_z)) / h)
        else:
            damping[j] = min(0.0, (ahead - value) / (2.0 * h))


# The evaluations of wrench_damping in order: the base (velocity -1: the state itself, only on
# a probe mesh apart), then forward steps of v_x and, central, v_y, v_z forward, omega central.
_PROBE_VELOCITY = (-1, 0, 1, 1, 2, 3, 3)
_PROBE_SIGN = (0.0, 1.0, 1.0, -1.0, 1.0, 1.0, -1.0)


@jit_inline
def linearly_implicit_euler(state, wrench, damping, mass, izz, dt, wheel_speed_rad_s, hold_horizontal,
                            hold_vertical):
    """SPEC §5 "Step size": one linearly implicit Euler step of the chassis velocity
    u = (v_x, v_y, v_z, omega), the sand wrench linearised about the current velocity with the
    diagonal sensitivity D = diag(dF/du) <= 0 of :func:`wrench_damping`,

        (M - dt D) (u_n - u_(n-1)) = dt (F + M g),   M = diag(m, m, m, I_zz),

    then positions from the new velocities, as in :func:`semi_implicit_euler` (with D = 0 the
    same update in exact arithmetic, though not bit for bit: the operations are ordered apart). As in implicit-damping integrators, the damping-like contact
    sensitivity that an explicit update cannot carry beyond dt = 2 m / |D| (3 ms vertically)
    then damps instead of chattering. The hold flags act as in :func:`semi_implicit_euler`.
    """
    vx = state.vx_m_s + wrench[0] * dt / (mass - dt * damping[0])
    vy = state.vy_m_s + wrench[1] * dt / (mass - dt * damping[1])
    vz = state.vz_m_s + (wrench[2] - mass * GRAVITY_M_S2) * dt / (mass - dt * damping[2])
    omega = state.yaw_rate_rad_s + wrench[3] * dt / (izz - dt * damping[3])
    return hold_and_advance(state, vx, vy, vz, omega, dt, wheel_speed_rad_s, hold_horizontal, hold_vertical)


@jit_inline
def rover_step(n, state, wheels, chassis, drive, sand, settings, buffers):
    """Step n (0 the first) of SPEC §5 from ``state`` (a :class:`RoverState` at t = n dt) to
    the next: returns a :class:`StepOutput` with the new state, and writes the per-wheel
    outputs at ``state``'s pose into ``buffers`` (:class:`StepBuffers`). Nothing in it judges
    whether the run should go on; that is the loop's (``run.run_rover``), which looks at
    ``state`` and these outputs before it takes the new state. Inlined into the loop (a real
    call would hand over the ~40 arrays of its records every step); callable on its own too,
    as tests/physics/test_rover_step.py calls it.
    """
    b = buffers
    speed = drive.wheel_speed_rad_s
    body_rotation(state.heading_rad, chassis.H_R_B, b.I_R_H, b.I_R_B)
    # 1. the sand on each wheel at the current pose
    b.raw_wrench[0], b.raw_wrench[1], b.raw_wrench[2], b.raw_wrench[3], evaluated = sand_on_wheels(
        wheels, chassis, state, b.I_R_B, speed, sand, b.I_force_N, b.drive_torque_Nm, b.moment_z_Nm, b.wheel_scratch)
    # 2. what the motors deliver and draw, from the raw (unfiltered) torques
    mech_power_W, elec_power_W = drive_powers(b.drive_torque_Nm, speed, drive.motor, b.current_A)
    # 3. the wrench the dynamics see
    low_pass(b.contact_wrench, b.raw_wrench, contact_blend(settings.dt_s, settings.contact_filter_s), n == 0)
    # 4. a parked rover is held by the sand's static strength, vertically while the raw force
    #    at rest carries the weight; then the velocity update, semi-implicit or linearly implicit
    hold = parked(state, speed, chassis.hold_reach_m, settings.rest_hold_m_s)
    hold_vertical = hold and b.raw_wrench[2] >= chassis.mass_kg * GRAVITY_M_S2
    if settings.integrator == INTEGRATOR_LINEARLY_IMPLICIT:
        if n % settings.jacobian_every == 0:
            wrench_damping(wheels, chassis, state, b.I_R_B, speed, sand, b.raw_wrench, b.damping, b.probe_I_force_N,
                           b.probe_drive_torque_Nm, b.probe_moment_z_Nm, b.wheel_scratch, settings.probe_apart)
        new_state = linearly_implicit_euler(state, b.contact_wrench, b.damping, chassis.mass_kg,
                                            chassis.yaw_inertia_kg_m2, settings.dt_s, speed, hold, hold_vertical)
    else:
        new_state = semi_implicit_euler(state, b.contact_wrench, chassis.mass_kg, chassis.yaw_inertia_kg_m2,
                                        settings.dt_s, speed, hold, hold_vertical)
    return StepOutput(new_state, mech_power_W, elec_power_W, evaluated)
