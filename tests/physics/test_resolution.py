"""Default mesh resolutions are converged (SPEC §3): at most 1 % change in F_z and in the axle
moment against four times the triangles, lug-pitch averaged, at the default operating point
and across 2-20 mm sinkage."""

import dataclasses
import math

import numpy as np
import pytest

from sandsteer.force import PreparedWheel, WheelState, evaluate_wrench
from sandsteer.geometry.wheels import GrouserWheel, SmoothWheel, SpiralWheel, refined_by_triangles
from sandsteer.resolution import check_resolution
from sandsteer.rover.simulate import GROUPS, Command, SimulationSettings, prepare_wheels, simulate
from sandsteer.rover.spec import RoverSpec
from sandsteer.task import ArcTask
from sandsteer.terrain.media import PRESETS

SAND = PRESETS["quartz_sand"]


@pytest.mark.parametrize("generator", [SmoothWheel(), GrouserWheel()], ids=lambda g: g.kind)
@pytest.mark.parametrize("model", ["drfm", "rft3d"])
def test_simple_wheels_converged_from_2_to_20_mm(generator, model):
    for check in check_resolution(generator, SAND, model, sinkages_m=(0.002, 0.008, 0.02)):
        assert check.refined_triangles > 3 * check.triangles
        assert check.converged, check


@pytest.mark.parametrize("model", ["drfm", "rft3d"])
def test_spiral_wheel_converged_at_8_and_20_mm(model):
    for check in check_resolution(SpiralWheel(), SAND, model, sinkages_m=(0.008, 0.02)):
        assert check.refined_triangles > 3 * check.triangles
        assert check.converged, check


def test_spiral_wheel_at_2_mm_is_within_3_percent():
    """At 2 mm below its lug tips the spiral wheel touches the sand with slivers of lug
    (F_z ~ 0.01 N, a six-hundredth of its share of the rover's weight); there the default
    mesh is converged to 3 %, not 1 % (documented in the README)."""
    (check,) = check_resolution(SpiralWheel(), SAND, "drfm", sinkages_m=(0.002,))
    assert abs(check.change_force_z) < 0.03 and abs(check.change_moment_y) < 0.03


def test_coarse_spiral_wheel_is_not_converged():
    """The check can fail: a wheel sixteen times coarser than the default (10 mm, 8 slices) is
    not converged (measured: F_z 2.1 %, M_y 2.1 %). With the clipped rule, the default
    quadrature, F_z and M_y converge fast: four times coarser passes this check (0.6 %, 0.7 %),
    and SPEC §3's criteria (F_x at 20 mm, every phase), tested below, decide the default."""
    coarse = SpiralWheel(segment_mm=10.0, slices=8)
    (check,) = check_resolution(coarse, SAND, "drfm", phases=64)
    assert not check.converged


@pytest.mark.parametrize("generator", [SmoothWheel(), GrouserWheel(), SpiralWheel()], ids=lambda g: g.kind)
def test_side_faces_converged_when_the_wheel_skids(generator):
    """Rolling straight, the flat side faces carry nothing; skidding sideways (v_y = v_x / 2,
    a 27 deg slip angle) they lead. Their coarser rings (side_factor) still converge at the
    default 8 mm and at 20 mm."""
    for check in check_resolution(generator, SAND, "drfm", sinkages_m=(0.008, 0.02), side_ratio=0.5):
        for change in (check.change_force_y, check.change_force_z, check.change_moment_y, check.change_moment_z):
            assert abs(change) <= 0.01, check


# --- SPEC §3's revised criteria, against a reference with at least 8x the triangles ---------

#: SPEC §3's wheel states: (sinkage [m], v_y / v_x): rolling at 2, 4, 8, 12, 20 mm and skidding
#: at 27 deg at 8 mm; 6 RPM, slip 0.2, the wheel centre at the same height on every mesh.
SPEC3_STATES = ((0.002, 0.0), (0.004, 0.0), (0.008, 0.0), (0.012, 0.0), (0.020, 0.0), (0.008, 0.5))
SPEC3_PHASES = 16


def spec3_table(wheel, quadrature="clipped", phases=SPEC3_PHASES):
    """(state, phase, component) F_x, F_y, F_z, M_y, M_z over one lug pitch of spin."""
    omega = 6.0 * 2.0 * math.pi / 60.0
    pitch = 2.0 * math.pi / 6
    out = np.zeros((len(SPEC3_STATES), phases, 5))
    for i, (sinkage, side) in enumerate(SPEC3_STATES):
        vx = 0.8 * omega * 0.06
        for k in range(phases):
            state = WheelState(pitch * k / phases, 0.06 - sinkage, (vx, side * vx, 0.0), omega)
            w = evaluate_wrench(wheel, state, SAND, quadrature=quadrature)
            out[i, k] = (*w.force_N, w.moment_Nm[1], w.moment_Nm[2])
    return out


def spec3_errors(got, ref):
    """Per state (worst pitch-mean error, worst single-phase error), as fractions of the
    reference's pitch-mean magnitude of each component (F_x, F_z, M_y; F_y and M_z too when
    skidding); at 2 mm of the 8 mm pitch means."""
    out = []
    for i, (_, side) in enumerate(SPEC3_STATES):
        comps = [0, 1, 2, 3, 4] if side else [0, 2, 3]
        judge = 2 if i == 0 else i
        scale = np.abs(ref[judge].mean(axis=0)[comps])
        mean = np.max(np.abs(got[i].mean(axis=0)[comps] - ref[i].mean(axis=0)[comps]) / scale)
        phase = np.max(np.abs(got[i][:, comps] - ref[i][:, comps]) / scale)
        out.append((mean, phase))
    return out


@pytest.fixture(scope="module")
def reference_wheels():
    """The rover on the default spiral wheel refined 8x in triangles (``wheel --refine 8``)
    and its (left, right) prepared wheels."""
    rover = RoverSpec(wheel=refined_by_triangles(SpiralWheel(), 8))
    mesh = rover.wheel.mesh()
    assert mesh.triangle_count >= 8 * SpiralWheel().triangle_count()
    return rover, (PreparedWheel.from_mesh(mesh), PreparedWheel.from_mesh(mesh.mirrored_y()))


@pytest.fixture(scope="module")
def spec3_reference(reference_wheels):
    """SPEC §3's table on the reference mesh, clipped rule."""
    return spec3_table(reference_wheels[1][0])


def test_default_spiral_wheel_meets_spec3_against_8x_the_triangles(spec3_reference):
    """SPEC §3 with the default (clipped) quadrature: pitch means within 1 % and every phase
    within 2 % at 4-20 mm rolling and 8 mm skidding, at 2 mm the means within 1 % of the 8 mm
    values, against the same wheel with 8.07x the triangles (102,116). Measured (16 phases;
    worst component, mean / phase %): 2 mm 0.03 / 0.06, 4 mm 0.51 / 1.08, 8 mm 0.21 / 0.38,
    12 mm 0.17 / 0.21, 20 mm 0.70 / 1.90 (F_x, a small net force: 0.2 N against F_z = 8 N),
    skidding 0.31 / 0.43."""
    errors = spec3_errors(spec3_table(PreparedWheel.from_mesh(SpiralWheel().mesh())), spec3_reference)
    for (sinkage, side), (mean, phase) in zip(SPEC3_STATES, errors):
        assert mean <= 0.01, (sinkage, side, mean)
        if sinkage != 0.002:
            assert phase <= 0.02, (sinkage, side, phase)


def test_spec3_fails_with_coarse_steep_faces(spec3_reference):
    """The criteria can fail, and the steep faces are not free: with their edges 1.6 segments
    long (4 mm) instead of 0.7, the wheel misses at 20 mm, where the instantaneous centre of
    rotation lies in the sand and the motion's direction turns across each steep face
    (measured: F_x 1.75 % pitch mean, 4.84 % worst phase)."""
    coarse = PreparedWheel.from_mesh(dataclasses.replace(SpiralWheel(), steep_factor=1.6).mesh())
    mean, phase = spec3_errors(spec3_table(coarse), spec3_reference)[4]
    assert mean > 0.01 or phase > 0.02


#: The rover-level check's runs stop at 4 s (800 steps of the default 5 ms, past the chatter
#: detector's start at 2 s, the rover on its arc): on the reference mesh a full G3 took 413 s
#: on this project's loaded machine and the shortened one 76 s (about 10 s per group on a quiet
#: core, the default mesh's run included).
ROVER_CHECK_S = 4.0


@pytest.mark.parametrize("group", ["G3", "G6"])
def test_default_wheel_rover_metrics_agree_with_8x_the_triangles(reference_wheels, group):
    """SPEC §3 at the rover level: G3 and G6 on the default wheel (clipped rule) agree with the
    same runs on the wheel with 8.07x the triangles within 1 % in eps_RMS and 0.3 % in both
    E_dist. Measured over 4 s (eps_RMS, E_elec, E_mech): G3 +0.36 %, -0.09 %, -0.22 %; G6
    -0.25 %, -0.09 %, -0.15 %; the full runs (``python benchmarks/mesh_rover.py 1 8``, README
    "Wheels"): G3 -0.69 %, -0.09 %, -0.21 %; G6 -0.25 %, -0.13 %, -0.19 %."""
    radius, steer, rpm = GROUPS[group]
    settings = SimulationSettings(duration_s=ROVER_CHECK_S)
    assert settings.quadrature == "clipped"
    runs = []
    for rover, wheels in ((RoverSpec(), prepare_wheels(RoverSpec())), reference_wheels):
        s = simulate(rover, SAND, Command(steer, rpm), ArcTask(radius), settings, wheels=wheels).summary
        assert s["status"] == "ok" and s["steps"] == 800
        runs.append(s)
    default, fine = runs
    assert default["eps_rms_m"] == pytest.approx(fine["eps_rms_m"], rel=0.01)
    assert default["e_dist_elec_J_per_m"] == pytest.approx(fine["e_dist_elec_J_per_m"], rel=0.003)
    assert default["e_dist_mech_J_per_m"] == pytest.approx(fine["e_dist_mech_J_per_m"], rel=0.003)
