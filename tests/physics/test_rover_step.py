"""One compiled rover step (kernels.rover.rover_step) against the NumPy transcription of SPEC §5
in tests/reference/rover_model.py, from a state that moves, turns and has some wheels in the
sand and some clear of it: the wrench, the per-wheel forces and drive torques, the motor
powers and currents, and the next state, for each integrator and contact treatment."""

import dataclasses
import math

import numpy as np
import pytest

from sandsteer.geometry.wheels import SpiralWheel
from sandsteer.kernels import rover as kr
from sandsteer.rover.simulate import (Command, Equilibrium, SimulationSettings, kernel_inputs, prepare_wheels,
                                      probe_wheels)
from sandsteer.rover.spec import RoverSpec
from sandsteer.task import ArcTask
from sandsteer.terrain.media import PRESETS
from tests.reference import rover_model as ref

SAND = PRESETS["quartz_sand"]
COARSE = RoverSpec(wheel=SpiralWheel(segment_mm=3.0, slices=8))
DRIVING = Command((7.0, 12.0), (6.0, 7.2, 4.8, 7.2))
STILL = Command((0.0, 0.0), (0.0,) * 4)
# nose down and rolled to the right: three wheels in the sand, the rear left one clear of it
POSE = Equilibrium(com_z_m=0.0, pitch_rad=0.03, roll_rad=0.02, sinkage_m=(0.0,) * 4, load_N=(0.0,) * 4, residual=0.0)
REL = 1e-10


@pytest.fixture(scope="module")
def wheels():
    return prepare_wheels(COARSE)


def _moving_state(com_z_m):
    return kr.RoverState(0.12, 0.03, com_z_m, 0.4, 0.031, 0.006, -0.004, 0.12, (0.3, 1.1, 2.0, 4.0))


def _setup(wheels, command, settings, com_z_m, spec=COARSE):
    # the reference steps on the centroid rule's wrench (numpy_model.wheel_wrench); the clipped
    # rule, the default, is checked against its own reference in test_quadrature
    settings = dataclasses.replace(settings, quadrature="centroid")
    pose = dataclasses.replace(POSE, com_z_m=com_z_m)
    inputs = kernel_inputs(spec, SAND, command, ArcTask(0.6), settings, wheels, pose, 10.0, 5, 100)
    steer = [math.radians(a) for a in command.steer_deg] + [0.0, 0.0]
    rover = ref.Rover(spec.mass_kg, spec.yaw_inertia, spec.wheel_centres_m(tuple(steer[:2])), np.array(steer),
                      pose.pitch_rad, pose.roll_rad, np.array(command.wheel_rpm) * 2.0 * math.pi / 60.0,
                      spec.motor.params() + (spec.motor.base_load_W,),
                      (wheels[0].centroids_b, wheels[0].normals_b, wheels[0].areas),
                      (wheels[1].centroids_b, wheels[1].normals_b, wheels[1].areas))
    sand = ref.Sand(settings.model, SAND.scale(settings.model), SAND.mu_surface, SAND.dynamic_coefficient(),
                    SAND.leading_ramp_deg)
    return inputs, rover, sand


def _as_reference(state):
    return ref.State(np.array([state.x_m, state.y_m, state.z_m]), state.heading_rad,
                     np.array([state.vx_m_s, state.vy_m_s, state.vz_m_s]), state.yaw_rate_rad_s,
                     np.array(state.spin_rad))


def _check_step(inputs, rover, sand, state, n, buffers, memory, implicit=False, jacobian_every=1, hold=0.0,
                probe_rover=None):
    """One kernel step and one reference step from the same state; returns the kernel's new state."""
    settings = inputs.settings
    out = kr.rover_step(n, state, inputs.wheels, inputs.chassis, inputs.drive, inputs.sand, settings, buffers)
    new, seen = ref.step(_as_reference(state), rover, sand, settings.dt_s, settings.contact_filter_s, memory,
                         first=n == 0, hold_speed=hold, implicit=implicit, refresh=n % jacobian_every == 0,
                         probe_rover=probe_rover)
    force_scale = np.linalg.norm(seen["raw"][:3])
    assert force_scale > 1.0  # the sand carries the rover
    torque_scale = force_scale * COARSE.wheel_radius_m
    np.testing.assert_allclose(buffers.raw_wrench[:3], seen["raw"][:3], rtol=0, atol=REL * force_scale)
    np.testing.assert_allclose(buffers.raw_wrench[3], seen["raw"][3], rtol=0, atol=REL * torque_scale)
    np.testing.assert_allclose(buffers.I_force_N, seen["forces"], rtol=0, atol=REL * force_scale)
    np.testing.assert_allclose(buffers.drive_torque_Nm, seen["drive"], rtol=0, atol=REL * torque_scale)
    np.testing.assert_allclose(buffers.contact_wrench[:3], seen["filtered"][:3], rtol=0, atol=REL * force_scale)
    np.testing.assert_allclose(buffers.current_A, seen["currents"], rtol=REL, atol=1e-15)
    assert out.mech_power_W == pytest.approx(seen["mech"], rel=REL, abs=1e-15)
    assert out.elec_power_W == pytest.approx(seen["supply"], rel=REL)
    # velocities to the force's tolerance over one step; positions and angles then nearly exact
    dv = REL * force_scale * settings.dt_s / COARSE.mass_kg
    new_state = out.state
    np.testing.assert_allclose([new_state.vx_m_s, new_state.vy_m_s, new_state.vz_m_s], new.velocity, rtol=0, atol=dv)
    domega = REL * torque_scale * settings.dt_s / COARSE.yaw_inertia
    assert new_state.yaw_rate_rad_s == pytest.approx(new.yaw_rate, rel=0, abs=domega + 1e-15)
    np.testing.assert_allclose([new_state.x_m, new_state.y_m, new_state.z_m], new.position, rtol=1e-14, atol=dv)
    assert new_state.heading_rad == pytest.approx(new.heading, rel=1e-14)
    np.testing.assert_allclose(new_state.spin_rad, new.spin, rtol=1e-15)
    return new_state, seen


def _clear_and_buried(seen):
    """Wheels that carry load and wheels clear of the sand, by the reference's forces."""
    loaded = np.linalg.norm(seen["forces"], axis=1) > 0.0
    return int(loaded.sum()), int((~loaded).sum())


COM_Z_M = 0.077  # with POSE: FL 4.7 mm, FR 10.2 mm, RR 3.3 mm in the sand, RL 1.9 mm clear of it


@pytest.mark.parametrize("filter_s", [0.01, 0.0])
def test_semi_implicit_step_matches_the_spec(wheels, filter_s):
    settings = SimulationSettings(dt_s=0.002, contact_filter_s=filter_s, integrator="semi-implicit", jacobian_every=1)
    inputs, rover, sand = _setup(wheels, DRIVING, settings, COM_Z_M)
    buffers, memory = kr.new_step_buffers(), {}
    state = _moving_state(COM_Z_M)
    for n in range(3):  # the filter's start, then two steps that blend
        state, seen = _check_step(inputs, rover, sand, state, n, buffers, memory)
        buried, clear = _clear_and_buried(seen)
        assert buried >= 2 and clear >= 1


#: A wheel finer than the coarse probe mesh's floor (2.5 mm, 10 slices), which its probes use.
FINER = RoverSpec(wheel=SpiralWheel(segment_mm=1.5, slices=12, side_factor=3.0, steep_factor=0.5))


@pytest.mark.parametrize("jacobian_mesh", ["run", "coarse", "coarse on a finer wheel"])
def test_linearly_implicit_step_matches_the_spec(wheels, jacobian_mesh):
    """The sensitivity's probes on the run's mesh, or on the coarse probe mesh: the test wheel
    is at its floor already, so that is its own mesh (the same bits as "run"); a finer wheel's
    probes take the floor's mesh, their forward differences from its own wrench at the state."""
    spec = FINER if jacobian_mesh.endswith("finer wheel") else COARSE
    mesh = jacobian_mesh.split()[0]
    wheels = prepare_wheels(spec) if spec is FINER else wheels
    settings = SimulationSettings(dt_s=0.005, contact_filter_s=0.0, integrator="linearly-implicit", jacobian_every=2,
                                  jacobian_mesh=mesh)
    inputs, rover, sand = _setup(wheels, DRIVING, settings, COM_Z_M, spec)
    probe_rover = None
    (left, right), apart = probe_wheels(spec, wheels, mesh)
    assert apart == inputs.settings.probe_apart == (spec is FINER)
    if apart:
        assert left.triangle_count == 6372 < wheels[0].triangle_count / 2
        probe_rover = dataclasses.replace(rover, left_mesh=(left.centroids_b, left.normals_b, left.areas),
                                          right_mesh=(right.centroids_b, right.normals_b, right.areas))
    buffers, memory = kr.new_step_buffers(), {}
    state = _moving_state(COM_Z_M)
    for n in range(3):  # refresh the sensitivity, reuse it, refresh again
        state, _ = _check_step(inputs, rover, sand, state, n, buffers, memory, implicit=True, jacobian_every=2,
                               probe_rover=probe_rover)
        assert np.all(memory["damping"] <= 0.0) and np.any(memory["damping"] < 0.0)
        np.testing.assert_allclose(buffers.damping, memory["damping"], rtol=1e-9, atol=1e-6)


def test_rest_hold_step_matches_the_spec(wheels):
    """Wheels still, the chassis creeping below the hold speed: held horizontally (and
    vertically only while the sand at rest carries the weight)."""
    settings = SimulationSettings(dt_s=0.002, contact_filter_s=0.01, integrator="semi-implicit", jacobian_every=1,
                                  rest_hold_m_s=1e-3)
    held_vertically = set()
    for com_z in (COM_Z_M, COM_Z_M - 0.014):
        inputs, rover, sand = _setup(wheels, STILL, settings, com_z)
        state = kr.RoverState(0.0, 0.0, com_z, 0.2, 1e-4, -2e-4, -1e-4, 1e-3, (0.0, 0.5, 1.0, 1.5))
        new, seen = _check_step(inputs, rover, sand, state, 0, kr.new_step_buffers(), {}, hold=1e-3)
        assert seen["parked"]
        assert new.vx_m_s == 0.0 and new.vy_m_s == 0.0 and new.yaw_rate_rad_s == 0.0
        assert (new.vz_m_s == 0.0) == (seen["raw"][2] >= COARSE.mass_kg * 9.81)
        held_vertically.add(new.vz_m_s == 0.0)
    assert held_vertically == {True, False}  # both sides of the vertical hold


def test_the_loop_is_warmed_up_once_per_process(wheels, monkeypatch):
    """simulate's warm-up is explicit: the first warm_up_loop of a process runs the loop for one
    step (compiling it or loading it from the cache) and says how long that took; later calls
    do nothing, and a run then reports no compile time."""
    from sandsteer.rover import simulate as sim

    monkeypatch.setattr(sim, "_loop_warm", False)
    settings = SimulationSettings(duration_s=0.01)
    inputs, _, _ = _setup(wheels, DRIVING, settings, COM_Z_M)
    assert sim.warm_up_loop(inputs) > 0.0
    assert sim.warm_up_loop(inputs) == 0.0
    result = sim.simulate(COARSE, SAND, DRIVING, ArcTask(0.6), settings, wheels=wheels)
    assert result.summary["compile_time_s"] == 0.0


def test_lowest_heights_are_the_minimum_of_the_dot_products():
    # the sinkage's kernel against the matrix product it replaced: the lowest of k points along
    # each of n directions, to rounding (the product may fuse multiply and add), NaN where a
    # direction is not finite, nothing for no direction
    rng = np.random.default_rng(3)
    points = rng.normal(0.0, 0.06, (210, 3))
    rows = rng.normal(0.0, 1.0, (3, 500))
    rows[:, 7] = [np.nan, 0.0, 1.0]
    lowest = kr.lowest_heights_m(points, rows)
    expected = (points @ rows).min(axis=0)
    assert np.isnan(lowest[7]) and np.isnan(expected[7])
    finite = np.arange(500) != 7
    assert lowest[finite] == pytest.approx(expected[finite], rel=0.0, abs=1e-15)
    assert kr.lowest_heights_m(points, np.zeros((3, 0))).shape == (0,)
