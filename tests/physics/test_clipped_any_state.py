"""The clipped kernel against the NumPy reference on any state, drawn by hypothesis (SPEC §4
step 3, "Quadrature"). A file of its own, so that the test runner can give it a worker of its own
beside test_quadrature.py's slow tests."""

import dataclasses
import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from sandsteer.force import PreparedWheel, spin_rotation
from sandsteer.geometry.wheels import SmoothWheel, SpiralWheel
from sandsteer.kernels.wrench import new_wrench_buffer, wheel_wrench
from sandsteer.terrain.media import PRESETS
from tests.reference import numpy_model as ref

SAND = PRESETS["quartz_sand"]

# the default spiral wheel and a smooth one, for the comparison with the reference on any state
_STATE_WHEELS = {"spiral": PreparedWheel.from_mesh(SpiralWheel().mesh()),
                "smooth": PreparedWheel.from_mesh(SmoothWheel(segment_mm=3.0).mesh())}


def _axis_rotation(axis, angle):
    c, s = math.cos(angle), math.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    rot = np.eye(3)
    rot[i, i] = rot[j, j] = c
    rot[i, j], rot[j, i] = -s, s
    return rot


@settings(max_examples=300, deadline=None)  # the first example compiles the kernel
@given(wheel_name=st.sampled_from(sorted(_STATE_WHEELS)), model=st.sampled_from(["drfm", "rft3d"]),
       sharp=st.booleans(), motion=st.sampled_from(["locked", "rolling", "skidding", "rest", "any"]),
       sinkage_m=st.floats(0.0, 0.03), spin_rad=st.floats(0.0, 2.0 * math.pi),
       roll_rad=st.floats(-0.3, 0.3), pitch_rad=st.floats(-0.3, 0.3), yaw_rad=st.floats(-math.pi, math.pi),
       speed_m_s=st.just(0.0) | st.floats(1e-3, 0.3), slip=st.floats(-0.5, 0.95), lateral=st.floats(-1.0, 1.0),
       spin_rpm=st.just(0.0) | st.floats(0.3, 12.0) | st.floats(-12.0, -0.3))
# the two the first runs found: a smooth wheel 0.1 um deep, locked and at rest
@example(wheel_name="smooth", model="drfm", sharp=False, motion="locked", sinkage_m=1.192092896e-07,
         spin_rad=4.91015625, roll_rad=0.0, pitch_rad=0.0, yaw_rad=0.0, speed_m_s=0.25, slip=0.0, lateral=0.0,
         spin_rpm=0.0)
@example(wheel_name="smooth", model="drfm", sharp=False, motion="rest", sinkage_m=1.192092896e-07,
         spin_rad=4.91015625, roll_rad=0.0, pitch_rad=0.0, yaw_rad=0.0, speed_m_s=0.0, slip=0.0, lateral=0.0,
         spin_rpm=0.0)
def test_clipped_kernel_matches_reference_on_any_state(wheel_name, model, sharp, motion, sinkage_m, spin_rad, roll_rad,
                                                       pitch_rad, yaw_rad, speed_m_s, slip, lateral, spin_rpm):
    """The clipped kernel's shortcuts (the kinds of cut, the early return above the sand, the
    spans) change nothing of the integral: on any state (locked, rolling, skidding, at rest,
    tilted, 0-30 mm deep, sharp rule or the default ramp, both models) its wrench is the NumPy
    reference's clip of every triangle (tests/reference/numpy_model.py) to 1e-12 of |F| in each
    force component and of |M| + 0.1 |F| R in each moment component (R the wheel's radius: the
    size of the terms of a moment near nothing), both widened by 1e-15 R / d_max for a wheel
    only d_max deep. Speeds are 0 or at least 1 mm/s and spins 0 or at least 0.3 RPM (a sweep's
    slowest wheel turns at 0.6): where a band of the patch moves slower than the rest speed of
    1e-6 m/s (rolling at 0.016 RPM, 0.6 mm wide) the kernel and the reference differ by up to 8e-4
    of |F|, main's kernel before issue 12 part 4 too (a known discrepancy, not yet explained). The counts of evaluated triangles are not compared here:
    with corners at the surface (hypothesis found a smooth wheel tilted 0.25 rad at sinkage 0,
    59 against 46) the two codes round parts of next to no measure differently."""
    wheel = _STATE_WHEELS[wheel_name]
    medium = dataclasses.replace(SAND, leading_ramp_deg=0.0) if sharp else SAND
    params = medium.model_params(model)
    dyn = medium.dynamic_coefficient()
    radius = wheel.outer_radius_m
    tilt = _axis_rotation(2, yaw_rad) @ _axis_rotation(0, roll_rad) @ _axis_rotation(1, pitch_rad)
    rot = tilt @ spin_rotation(spin_rad)
    centre = np.array([0.0, 0.0, radius - sinkage_m])
    axle = tilt[:, 1]
    forward = tilt[:, 0]
    spin = spin_rpm * 2.0 * math.pi / 60.0
    if motion == "locked":
        velocity, omega = speed_m_s * forward, np.zeros(3)
    elif motion == "rolling":
        velocity, omega = (1.0 - slip) * spin * radius * forward, spin * axle
    elif motion == "skidding":
        velocity, omega = speed_m_s * (forward + lateral * axle), spin * axle
    elif motion == "rest":
        velocity, omega = np.zeros(3), np.zeros(3)
    else:
        velocity = speed_m_s * (forward + lateral * axle + slip * tilt[:, 2])
        omega = spin * axle + lateral * 0.1 * forward
    model_id = 0 if model == "drfm" else 1
    new = new_wrench_buffer()
    wheel_wrench(*wheel.kernel_mesh_args("clipped"), rot, centre, velocity, omega, 0.0, model_id, params, dyn, new)
    force, moment, _ = ref.clipped_wheel_wrench(
        wheel.vertices_b, wheel.normals_b, rot, centre, velocity, omega, 0.0, model, medium.scale(model),
        mu_surf=medium.mu_surface, dyn_coef=dyn, leading_ramp_deg=medium.leading_ramp_deg)
    old = np.concatenate([force, moment])
    force_scale = np.linalg.norm(old[:3])
    # a moment that vanishes by symmetry (a smooth wheel at rest) is the rounding of its sum, whose
    # terms r x F are up to |F| R: a tenth of that is part of the scale
    moment_scale = np.linalg.norm(old[3:]) + 0.1 * force_scale * radius
    # a corner's depth is z_s - p_z, a difference of lengths of order R: rounded to some 1e-16 R
    # either way, so a wheel buried only d_max deep agrees to about 1e-16 R / d_max relative
    # (hypothesis found 0.1 um: 5e-11); beyond 1 mm that floor is below 1e-13
    deepest_m = -(centre[2] + (wheel.vertices_b.reshape(-1, 3) @ rot.T)[:, 2].min())
    rel = 1e-12 + (1e-15 * radius / deepest_m if deepest_m > 0.0 else 0.0)
    assert np.max(np.abs(new[:3] - old[:3])) <= rel * force_scale
    assert np.max(np.abs(new[3:] - old[3:])) <= rel * moment_scale
