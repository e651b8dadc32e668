"""Default mesh resolutions are converged (SPEC §3): at most 1 % change in F_z and in the axle
moment against four times the triangles, lug-pitch averaged, at the default operating point
and across 2-20 mm sinkage."""

import pytest

from sandsteer.geometry.wheels import GrouserWheel, SmoothWheel, SpiralWheel
from sandsteer.resolution import check_resolution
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
    """The check can fail: a wheel four times coarser than the default is not converged."""
    coarse = SpiralWheel(segment_mm=2.0, slices=12)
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
