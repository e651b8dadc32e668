"""Closed-loop arc following, compiled (issue 16): the controller that the time loop
(:func:`sandsteer.kernels.run.run_rover`) calls at the control rate.

What it reads is what a motion-capture system or an IMU with odometry gives: the chassis pose
(x, y, heading) and its rates (the horizontal velocity and the yaw rate), never the sand's
state. What it sets, around the feed-forward strategy (the sweep's five parameters, SPEC §7),
is the command of every actuator: the two front steering angles and the four wheel speeds.
Between updates the commands are held (a zero-order hold, as a microcontroller's loop holds its
outputs), so they change only at the control instants t_k = k T_c, T_c a whole number of steps.

The law (:func:`arc_feedback`), for the left arc of radius R about the centre (0, R) (SPEC §7):

* steering, Stanley's law (Hoffmann, Tomlin, Montemerlo & Thrun, "Autonomous automobile
  trajectory tracking for off-road driving", American Control Conference 2007, eq. 3 there):
  at the CoM p (the point the task scores, SPEC §7), the cross-track error e = |p - c| - R
  (positive outside the arc) and the heading error psi = theta_path - chi, theta_path =
  atan2(x, R - y) the tangent's heading at the nearest arc point, give

      delta_fb = k_psi psi + atan(k_e e / (v_soft + v)),

  added to both front angles' feed-forward; v the forward speed. v_soft (Hoffmann's
  softening constant) keeps the law finite at the start, where v = 0. Two changes from
  Hoffmann's car. The reference point is the CoM, not the front axle: a front-axle point held
  on the arc puts the CoM a^2 / (2R) inside it (14 mm on the 0.6 m arc). And chi is the course (the direction the chassis moves, atan2 of the velocity
  plus :data:`COURSE_BLEND_M_S` along the heading), not the heading. On sand the rover crabs:
  measured on G3, the heading lags the course by several degrees all along the arc, and a
  heading-based law read that sideslip as a heading error and held both wheels at the 15 deg
  stop while the rover ran 15 mm inside the arc. The cross-track error changes at
  de/dt = -v sin(chi - theta_path), so the course, not the heading, is the derivative Stanley's
  second term needs;
* wheel speeds, yaw-rate feedback on the left/right difference: the reference yaw rate is the
  arc's, v / R, plus the kinematic yaw rate v tan(delta_fb) / L (L the wheelbase) that the
  steering correction asks for, so that the speed difference carries the correction where the
  steering has reached its stop; against the measured yaw rate r, the speed difference
  integrates the yaw-rate error,

      Delta_k = Delta_(k-1) + k_I T_c (r_ref - r),   |Delta_k| <= a omega_ff,FL,
      omega_i = omega_ff,i -+ Delta_k      (- left wheels, + right wheels),

  the differential-drive way to turn (Coulter 1992's pure-pursuit report names the same
  kinematic split of a curvature command onto the two sides). Integral, not proportional:
  on sand the yaw rate follows the wheel speeds within milliseconds (the resistive forces
  are stiff), so a proportional loop sampled at T_c is a map r_k+1 = r_ff + g k_r (r_ref - r_k)
  that diverges once g k_r > 1; measured with k_r = 6 (rad/s of wheel per rad/s of yaw) it held
  G3 at 0.55 % of R but oscillated by +-3 rad/s on G1 and G2 until the chatter rule stopped
  them. The integrator is stable for g k_I T_c < 2 and leaves no steady yaw-rate error. The
  authority a bounds it (anti-windup).

Each steering angle is then limited to +-steer_limit_rad and its change per update to
steer_rate_rad_s T_c (the servo's slew rate), in that order, so neither is ever exceeded.

Steering moves in steps. A command held over each control period leaves delta constant
between instants (delta_dot = 0 inside every time step), so SPEC §4 step 2's "+ steering rate
if steering moves" has no term to add within a step: the element velocities of the open-loop
kernel hold unchanged. The step of delta at an instant is the servo's motion, and its work
W = -tau_sand Delta delta (tau_sand the sand's moment on the wheel about the pivot's vertical
axis, :func:`pivot_moment_Nm`) is what :func:`servo_work_J` books (issue 16 part 5).
"""

import math
from collections import namedtuple

from .jit import jit_inline

#: The controller's settings, SI: enabled (False: open loop, the loop never calls the law);
#: period_steps T_c / dt (>= 1); k_heading k_psi [-] and k_cross_1_s k_e [1/s] of Stanley's
#: law, soft_speed_m_s its v_soft [m/s]; k_yaw_s k_I [(rad/s of wheel) per (rad of yaw)
#: per s, i.e. 1/s] of the yaw-rate integral; speed_authority a, the largest speed difference as
#: a fraction of the FL feed-forward speed [-]; steer_limit_rad the steering range +-[rad]; steer_rate_rad_s the
#: servo's slew-rate limit [rad/s]; radius_m R of the arc [m]; servo_efficiency eta_s
#: (0, 1] of the steering servos (electrical energy = work / eta_s); feedforward_steer_rad the
#: strategy's FL, FR angles (a 2-tuple) [rad], which the rover starts at (open loop: keeps);
#: B_pivot_m (2, 3) the FL, FR steering pivots relative to the CoM in B [m] and
#: pivot_offset_m d_m (SPEC §1), from which a steered wheel's centre is rebuilt
#: (:func:`steer_wheel`); wheelbase_m L [m] of the kinematic yaw rate.
ControllerParams = namedtuple(
    "ControllerParams",
    ("enabled", "period_steps", "k_heading", "k_cross_1_s", "soft_speed_m_s", "k_yaw_s", "speed_authority", "steer_limit_rad",
     "steer_rate_rad_s", "radius_m", "servo_efficiency", "feedforward_steer_rad", "B_pivot_m",
     "pivot_offset_m", "wheelbase_m"),
)

#: The speed [m/s] of the heading's share in the course chi = atan2(v + v_b e_theta): at rest
#: the course is the heading, at the drive's 4 cm/s the heading weighs 2.5 %. 1 mm/s is the
#: rest hold's speed (SimulationSettings.rest_hold_m_s), below which the chassis is at rest.
COURSE_BLEND_M_S = 1e-3


@jit_inline
def wrap_angle_rad(angle):
    """``angle`` [rad] wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@jit_inline
def control_instant(step, period_steps):
    """Is step n a control instant (n = k T_c / dt)? The zero-order hold updates there only."""
    return step % period_steps == 0


@jit_inline
def arc_feedback(x_m, y_m, heading_rad, vx_m_s, vy_m_s, yaw_rate_rad_s, params):
    """The feedback of the law in the module docstring at the pose (x_m, y_m, heading_rad)
    [m, m, rad] moving at (vx_m_s, vy_m_s) [m/s] (world frame) and yaw_rate_rad_s [rad/s]:
    returns (delta_fb [rad] added to both front steering angles, r_ref - r [rad/s] the yaw-rate
    error the speed difference integrates, :func:`speed_difference`)."""
    p = params
    c = math.cos(heading_rad)
    s = math.sin(heading_rad)
    v = max(0.0, vx_m_s * c + vy_m_s * s)  # forward speed; a rover backing up gets no boost of the gain
    # Stanley (Hoffmann et al. 2007, eq. 3): heading (here course) error plus the cross-track term
    cross_m = math.hypot(x_m, y_m - p.radius_m) - p.radius_m
    path_heading = math.atan2(x_m, p.radius_m - y_m)
    course = math.atan2(vy_m_s + COURSE_BLEND_M_S * s, vx_m_s + COURSE_BLEND_M_S * c)
    delta_fb = p.k_heading * wrap_angle_rad(path_heading - course) + math.atan(
        p.k_cross_1_s * cross_m / (p.soft_speed_m_s + v))
    # yaw-rate feedback on the speed difference: the arc's v / R and the correction's yaw rate
    # (its tangent capped at the steering stop, so a far-off rover is not spun in place)
    correction = min(p.steer_limit_rad, max(-p.steer_limit_rad, delta_fb))
    reference = v / p.radius_m + v * math.tan(correction) / p.wheelbase_m
    return delta_fb, reference - yaw_rate_rad_s


@jit_inline
def speed_difference(previous_rad_s, yaw_error_rad_s, feedforward_fl_rad_s, params, dt_s):
    """The integral of the yaw-rate error: Delta_k = Delta_(k-1) + k_I T_c (r_ref - r) [rad/s],
    clamped to +-speed_authority |omega_ff,FL| (anti-windup)."""
    limit = params.speed_authority * abs(feedforward_fl_rad_s)
    new = previous_rad_s + params.k_yaw_s * params.period_steps * dt_s * yaw_error_rad_s
    return min(limit, max(-limit, new))


@jit_inline
def max_steer_step_rad(params, dt_s):
    """The largest change of a steering angle per update [rad]: steer_rate_rad_s T_c."""
    return params.steer_rate_rad_s * params.period_steps * dt_s


@jit_inline
def new_steer_rad(wanted_rad, previous_rad, max_step_rad, limit_rad):
    """Range first, then rate: ``wanted_rad`` clamped to +-limit_rad, then its change from
    ``previous_rad`` (inside the range) clamped to +-max_step_rad [rad]; the result lies in
    the range and within max_step_rad of the previous angle."""
    target = min(limit_rad, max(-limit_rad, wanted_rad))
    return previous_rad + min(max_step_rad, max(-max_step_rad, target - previous_rad))


@jit_inline
def pivot_moment_Nm(I_force_N_i, moment_z_Nm, lever_x_m, lever_y_m):
    """The sand's moment on one steered wheel about its pivot's vertical axis [N m]: its moment
    about the wheel centre (z part, ``moment_z_Nm``) plus r x F of the force I_force_N_i (3,)
    [N] with the lever (lever_x_m, lever_y_m) from the pivot to the wheel centre in I [m]."""
    return moment_z_Nm + lever_x_m * I_force_N_i[1] - lever_y_m * I_force_N_i[0]


@jit_inline
def servo_work_J(pivot_moment, step_rad):
    """Work [J] a steering servo does to turn its wheel by ``step_rad`` [rad] against the
    sand's pivot moment ``pivot_moment`` [N m]: W = max(-tau Delta delta, 0), the sand doing
    the work when it turns the wheel the way it pushes (no regeneration, as for the drive
    motors in SPEC §6)."""
    return max(0.0, -pivot_moment * step_rad)


@jit_inline
def steer_wheel(j, delta_rad, params, B_wheel_centre_m, B_R_W):
    """Set front wheel j (0 FL, 1 FR) to the steering angle delta_rad [rad] in the chassis
    records' arrays: its centre r = p_pivot + R_z(delta) [0, +-d_m, 0] (SPEC §1, + for the left
    wheel) into B_wheel_centre_m[j] and R_z(delta) into B_R_W[j]."""
    side = 1.0 if j == 0 else -1.0
    c = math.cos(delta_rad)
    s = math.sin(delta_rad)
    d = params.pivot_offset_m
    B_wheel_centre_m[j, 0] = params.B_pivot_m[j, 0] - s * side * d
    B_wheel_centre_m[j, 1] = params.B_pivot_m[j, 1] + c * side * d
    B_wheel_centre_m[j, 2] = params.B_pivot_m[j, 2]
    B_R_W[j, 0, 0] = c
    B_R_W[j, 0, 1] = -s
    B_R_W[j, 1, 0] = s
    B_R_W[j, 1, 1] = c
