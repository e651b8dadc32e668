"""Slow, obviously-correct NumPy transcription of one rover step (SPEC §5, with §6's motors).

Written from the SPEC, not from the kernels, to check ``sandsteer.kernels.rover.rover_step``
as ``numpy_model`` checks the wheel kernel. The wrench of the sand on one wheel is
``numpy_model.wheel_wrench`` (SPEC §4); everything the rover adds is here, one step of the SPEC
a few lines each, in world-frame vectors (SPEC §1: I the world frame, B the chassis, W_i the
wheels). SI units throughout.

Choices the SPEC leaves open, made here as sandsteer documents them:

* The chassis speed of the rest hold (SPEC §5 "Rest hold") is that of its fastest point within
  the wheel centres' horizontal reach: |v| + |omega| max_i |r_i,xy|.
* The linearised integrator (SPEC §5 "Step size") uses the diagonal of the wrench's velocity
  Jacobian by differences of 1e-3 m/s (velocities) and 1e-2 rad/s (yaw rate), forward for v_x
  and v_z and central for v_y and omega (which change sign in the mirror image), each entry
  clipped at 0 from above (README and kernels.rover: only its damping part), and solves
  (M - dt D)(u_n - u) = dt (F + M g) with M = diag(m, m, m, I_zz).
* The contact low-pass (SPEC §5 "Stiffness warning") acts on (F_x, F_y, F_z, tau_z) as
  w_n = w + a (raw_n - w), a = dt / (tau + dt), w started from the first raw wrench; the motors
  take the raw torques.
"""

import math
from dataclasses import dataclass

import numpy as np

from . import numpy_model as wheel_model

G = np.array([0.0, 0.0, -9.81])  # SPEC §5
JACOBIAN_STEPS = (1e-3, 1e-3, 1e-3, 1e-2)  # [m/s, m/s, m/s, rad/s], see the module docstring


def rot_x(a):
    return np.array([[1.0, 0.0, 0.0], [0.0, math.cos(a), -math.sin(a)], [0.0, math.sin(a), math.cos(a)]])


def rot_y(a):
    return np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]])


def rot_z(a):
    return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])


@dataclass
class Rover:
    """What the step needs of the rover: mass [kg], I_zz [kg m^2], wheel centres r_i in B (4, 3)
    [m], steering angles delta_i (4,) [rad], static pitch and roll [rad], wheel speeds (4,)
    [rad/s], motor (G, eta_g, k_t, R_w, I_0, eta_d, P_base), and the left-hand and mirrored
    meshes as (centroids, normals, areas) in the wheel's own frame."""

    mass: float
    izz: float
    centres_B: np.ndarray
    steer: np.ndarray
    pitch: float
    roll: float
    wheel_speed: np.ndarray
    motor: tuple
    left_mesh: tuple
    right_mesh: tuple


@dataclass
class Sand:
    """The medium as ``numpy_model.wheel_wrench`` takes it."""

    model: str
    scale: float
    mu_surf: float
    dyn_coef: float
    leading_ramp_deg: float


def sand_wrench(rover, sand, position, heading, velocity, yaw_rate, spin):
    """SPEC §5, net sand wrench: per wheel i the pose R_i = R_z(theta) R_tilt R_z(delta_i)
    R_y(phi_i), centre c_i = p + r_i (r_i = R_z(theta) R_tilt r_i^B), centre velocity
    v + omega Z x r_i, wheel angular velocity phi_dot_i y_w,i + omega Z. Returns the total force
    (3,) [N], tau_z = [sum r_i x F_i + M_i]_z [N m], the per-wheel forces (4, 3) [N] and the
    drive torques tau_i = -M_i . y_w,i [N m] (the motor holds the prescribed speed against the
    sand)."""
    tilt = rot_y(rover.pitch) @ rot_x(rover.roll)
    body = rot_z(heading) @ tilt
    forces, drive = np.zeros((4, 3)), np.zeros(4)
    total, tau_z = np.zeros(3), 0.0
    for i in range(4):
        frame = body @ rot_z(rover.steer[i])
        axle = frame[:, 1]
        r = body @ rover.centres_B[i]
        mesh = rover.left_mesh if i % 2 == 0 else rover.right_mesh
        force, moment, _ = wheel_model.wheel_wrench(
            *mesh, frame @ rot_y(spin[i]), position + r, velocity + np.cross([0.0, 0.0, yaw_rate], r),
            rover.wheel_speed[i] * axle + np.array([0.0, 0.0, yaw_rate]), 0.0, sand.model, sand.scale,
            mu_surf=sand.mu_surf, dyn_coef=sand.dyn_coef, leading_ramp_deg=sand.leading_ramp_deg)
        forces[i] = force
        drive[i] = -moment @ axle
        total += force
        tau_z += (np.cross(r, force) + moment)[2]
    return total, tau_z, forces, drive


def motor_supply_power(tau, omega, motor):
    """SPEC §6 for one wheel: (P_m / eta_d clipped at 0 [W], I_m [A])."""
    gear, eta_g, k_t, r_w, i_0, eta_d, _ = motor
    driving = tau * omega >= 0.0
    tau_m = tau / (gear * eta_g) if driving else tau * eta_g / gear
    omega_m = gear * omega
    current = tau_m / k_t + i_0 * np.sign(omega_m)
    power = current**2 * r_w + k_t * omega_m * current
    return max(power, 0.0) / eta_d, current


def drive_powers(drive, rover):
    """SPEC §6: mechanical sum max(tau_i omega_i, 0) and supply sum P_i + P_base [W], currents."""
    mech = sum(max(t * w, 0.0) for t, w in zip(drive, rover.wheel_speed))
    supply = [motor_supply_power(t, w, rover.motor) for t, w in zip(drive, rover.wheel_speed)]
    return mech, sum(p for p, _ in supply) + rover.motor[6], np.array([c for _, c in supply])


@dataclass
class State:
    """SPEC §1: CoM position p (3,) [m], heading [rad], velocity v (3,) [m/s], yaw rate [rad/s],
    spin angles (4,) [rad]."""

    position: np.ndarray
    heading: float
    velocity: np.ndarray
    yaw_rate: float
    spin: np.ndarray


def sum_wrench(rover, sand, state):
    """(F_x, F_y, F_z, tau_z) of the sand on ``rover`` at ``state``."""
    force, tau_z, _, _ = sand_wrench(rover, sand, state.position, state.heading, state.velocity, state.yaw_rate,
                                     state.spin)
    return (*force, tau_z)


def step(state, rover, sand, dt, filter_s, memory, first, hold_speed=0.0, implicit=False, refresh=True, probe_rover=None):
    """One step of SPEC §5 from ``state``. ``memory`` is a dict carried between steps ("filtered":
    the low-passed wrench, "damping": the linearised integrator's D); ``first`` starts the
    filter; ``refresh`` recomputes D, from ``probe_rover`` (the rover with the probes' meshes) when
    given, its forward differences then from that rover's own wrench at the state. Returns
    (new state, a dict of what the step saw)."""
    force, tau_z, forces, drive = sand_wrench(rover, sand, state.position, state.heading, state.velocity,
                                              state.yaw_rate, state.spin)
    mech, supply, currents = drive_powers(drive, rover)
    raw = np.array([*force, tau_z])
    blend = 1.0 if filter_s <= 0.0 else dt / (filter_s + dt)
    filtered = raw.copy() if first else memory["filtered"] + blend * (raw - memory["filtered"])
    memory["filtered"] = filtered
    # rest hold
    reach = max(math.hypot(*c[:2]) for c in rover.centres_B)
    parked = (hold_speed > 0.0 and not np.any(rover.wheel_speed)
              and np.linalg.norm(state.velocity) + abs(state.yaw_rate) * reach < hold_speed)
    hold_vertical = parked and raw[2] >= rover.mass * -G[2]
    u = np.array([*state.velocity, state.yaw_rate])
    inertia = np.array([rover.mass, rover.mass, rover.mass, rover.izz])
    gravity = np.array([*(rover.mass * G), 0.0])
    if implicit:
        if refresh:
            damping = np.zeros(4)
            prober = rover if probe_rover is None else probe_rover
            base = raw if probe_rover is None else np.array(sum_wrench(probe_rover, sand, state))
            for j, h in enumerate(JACOBIAN_STEPS):
                def probe(step):
                    du = np.zeros(4)
                    du[j] = step
                    f, t, _, _ = sand_wrench(prober, sand, state.position, state.heading, u[:3] + du[:3],
                                             u[3] + du[3], state.spin)
                    return np.array([*f, t])[j]
                # v_y and omega (odd in the mirror y -> -y) centrally, v_x and v_z forward
                slope = (probe(h) - probe(-h)) / (2 * h) if j in (1, 3) else (probe(h) - base[j]) / h
                damping[j] = min(0.0, slope)
            memory["damping"] = damping
        u_new = u + dt * (filtered + gravity) / (inertia - dt * memory["damping"])
    else:
        u_new = u + (filtered + gravity) / inertia * dt
    if parked:
        u_new[[0, 1, 3]] = 0.0
    if hold_vertical:
        u_new[2] = 0.0
    new = State(state.position + u_new[:3] * dt, state.heading + u_new[3] * dt, u_new[:3], u_new[3],
                state.spin + rover.wheel_speed * dt)
    seen = {"raw": raw, "forces": forces, "drive": drive, "currents": currents, "mech": mech, "supply": supply,
            "filtered": filtered, "parked": parked}
    return new, seen
