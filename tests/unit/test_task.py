"""The reference arc and the path metrics (SPEC §7, §8).

The RMS error is checked against paths whose error is known in closed form (a concentric arc
at distance d scores |d|), and against the exact distance to the continuous arc written out
here; the path length against circle arcs and straight lines; the resampling against a noisy
capture of a known arc, whose raw length is inflated by the predicted sigma^2 / h^2.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sandsteer.errors import InputError
from sandsteer.task import (
    ARC_SPACING_M,
    ArcMetrics,
    ArcTask,
    arc_metrics,
    energy_per_distance_J_per_m,
    error_along_path_m,
    path_length_m,
    resample_path,
    rms_error_m,
)

PROPERTY = settings(max_examples=30, deadline=None)
STUDY_RADII_M = (0.45, 0.60, 0.90)  # SPEC §7
CAPTURE_SIGMA_M = 1e-4  # motion-capture accuracy, SPEC §8


def concentric_arc(task, radius_m, samples=2500):
    """(samples, 2) points [m] on the circle of radius_m about the task's centre, over its sector
    (2,500 samples: a 25 s run at 100 Hz)."""
    s = np.linspace(0.0, task.sector_rad, samples)
    return np.column_stack((radius_m * np.sin(s), task.radius_m - radius_m * np.cos(s)))


def exact_arc_distance_m(task, xy):
    """(M,) distance [m] of xy to the continuous arc: radial inside the sector, to the nearer end
    outside it (for a sector <= pi the angularly nearer end is the nearer one)."""
    xy = np.asarray(xy, dtype=float)
    rel = xy - task.centre_m
    r = np.hypot(rel[:, 0], rel[:, 1])
    phi = np.arctan2(xy[:, 0], task.radius_m - xy[:, 1])
    ends = task.points(spacing_m=10.0)[[0, -1]]
    to_ends = np.min(np.linalg.norm(xy[:, None, :] - ends[None, :, :], axis=2), axis=1)
    return np.where((phi >= 0.0) & (phi <= task.sector_rad), np.abs(r - task.radius_m), to_ends)


# --- the arc -----------------------------------------------------------------------------------


@pytest.mark.parametrize("radius_m", STUDY_RADII_M)
@pytest.mark.parametrize("spacing_m", [ARC_SPACING_M, 1e-3, 7e-3])
def test_points_are_on_the_arc_with_bounded_spacing_and_exact_ends(radius_m, spacing_m):
    task = ArcTask(radius_m)
    points = task.points(spacing_m)
    chords = np.hypot(*np.diff(points, axis=0).T)
    assert chords.max() <= spacing_m
    # not needlessly dense either: one segment fewer would break the bound
    assert len(chords) == math.ceil(task.length_m / spacing_m)
    np.testing.assert_allclose(np.linalg.norm(points - task.centre_m, axis=1), radius_m, rtol=0, atol=1e-12)
    assert tuple(points[0]) == (0.0, 0.0)
    assert tuple(points[-1]) == (radius_m * math.sin(math.pi / 2), radius_m - radius_m * math.cos(math.pi / 2))
    # turning left: y grows, and the tangent at the start is +X (the start pose's heading)
    assert np.all(np.diff(points[:, 1]) > 0)
    assert task.start_pose() == (0.0, 0.0, 0.0)
    start_tangent = points[1] - points[0]
    assert abs(math.atan2(start_tangent[1], start_tangent[0])) <= spacing_m / radius_m


def test_default_points_are_the_metric_samples():
    task = ArcTask(0.6)
    assert len(task.points()) == math.ceil(task.length_m / ARC_SPACING_M) + 1


@pytest.mark.parametrize("radius_m", STUDY_RADII_M)
def test_swept_angle_is_zero_at_the_start_and_the_sector_at_the_end(radius_m):
    task = ArcTask(radius_m)
    assert task.swept_angle(0.0, 0.0) == 0.0
    end = task.points()[-1]
    assert task.swept_angle(*end) == pytest.approx(math.pi / 2, abs=1e-15)
    # it is the polar angle about the centre, whatever the distance from it
    s = np.linspace(-1.0, 3.0, 41)
    for r in (0.5 * radius_m, radius_m, 2.0 * radius_m):
        np.testing.assert_allclose(task.swept_angle(r * np.sin(s), radius_m - r * np.cos(s)), s, atol=1e-12)


@pytest.mark.parametrize("sector_rad", [math.pi / 2, math.pi / 3, math.pi])
def test_completed_flips_at_the_end_of_the_sector(sector_rad):
    task = ArcTask(0.6, sector_rad)
    s = sector_rad + np.array([-1e-6, -1e-9, 1e-9, 1e-6])
    if sector_rad == math.pi:
        s = s[:2]  # beyond pi the angle wraps to -pi: the reason the sector is capped at pi
    x, y = 0.6 * np.sin(s), 0.6 - 0.6 * np.cos(s)
    expected = s >= sector_rad
    np.testing.assert_array_equal(task.completed(x, y), expected)
    assert not task.completed(0.0, 0.0)
    # the arc's own end point completes, though atan2 may read it back an ulp short
    assert task.completed(*task.points()[-1])


def test_sector_beyond_pi_is_refused():
    with pytest.raises(InputError, match="sector"):
        ArcTask(0.6, math.pi + 1e-9)


def test_durations():
    task = ArcTask(0.6)
    rim_speed_m_s = 6.0 * 2.0 * math.pi / 60.0 * 0.06
    assert task.default_t_max_s(6, 0.06) == pytest.approx(2.0 * 0.6 * (math.pi / 2) / rim_speed_m_s, rel=1e-14)
    assert task.default_t_max_s(6, 0.06) == pytest.approx(50.0, rel=1e-12)
    assert task.nominal_duration_s(rim_speed_m_s) == pytest.approx(25.0, rel=1e-12)
    # SPEC §7: the 0.90 m arc (1.41 m) takes 37 s at 3.8 cm/s, more than the study's 30 s
    assert ArcTask(0.9).nominal_duration_s(0.038) == pytest.approx(37.2, abs=0.05)
    # T_max scales with the arc length and inversely with the wheel speed
    assert ArcTask(0.9).default_t_max_s(6, 0.06) == pytest.approx(75.0, rel=1e-12)
    assert task.default_t_max_s(12, 0.06) == pytest.approx(25.0, rel=1e-12)


# --- RMS error ---------------------------------------------------------------------------------


@pytest.mark.parametrize("radius_m", STUDY_RADII_M)
@pytest.mark.parametrize("offset_m", [0.01, 0.05, -0.02])
def test_concentric_arc_scores_its_offset(radius_m, offset_m):
    task = ArcTask(radius_m)
    xy = concentric_arc(task, radius_m + offset_m)
    assert rms_error_m(task, xy) == pytest.approx(abs(offset_m), abs=1e-6)
    np.testing.assert_allclose(error_along_path_m(task, xy), abs(offset_m), atol=1e-6)
    metrics = arc_metrics(task, xy)
    assert metrics.eps_rms_rel == pytest.approx(abs(offset_m) / radius_m, abs=1e-6 / radius_m)


def test_points_on_the_arc_score_zero():
    task = ArcTask(0.6)
    on_arc = task.points()[[0, 17, 4000, -1]]
    assert rms_error_m(task, on_arc) == 0.0
    assert rms_error_m(task, [[0.0, 0.0]]) == 0.0


def test_only_the_sector_counts():
    task = ArcTask(0.6)
    # the continuation of the circle past the arc's end is measured to the end point (R, R)
    beyond = [[0.6 * math.sin(math.pi / 2 + 0.5), 0.6 - 0.6 * math.cos(math.pi / 2 + 0.5)]]
    assert rms_error_m(task, beyond) == pytest.approx(2 * 0.6 * math.sin(0.25), abs=1e-9)
    # and the centre is R from every arc point
    assert rms_error_m(task, [[0.0, 0.6]]) == pytest.approx(0.6, abs=1e-12)


def test_error_is_averaged_in_quadrature():
    task = ArcTask(0.6)
    # three samples at radial errors 0, 0.03, 0.04 m at different angles: sqrt((0 + 9 + 16) / 3) cm
    s = np.array([0.2, 0.7, 1.3])
    r = 0.6 + np.array([0.0, 0.03, -0.04])
    xy = np.column_stack((r * np.sin(s), 0.6 - r * np.cos(s)))
    assert rms_error_m(task, xy) == pytest.approx(math.sqrt(25e-4 / 3), abs=1e-7)


coordinate = st.floats(-2.0, 2.0, allow_nan=False)
paths = st.lists(st.tuples(coordinate, coordinate), min_size=1, max_size=40)


@PROPERTY
@given(xy=paths, seed=st.integers(0, 2**32 - 1), radius_m=st.floats(0.2, 1.5))
def test_rms_error_ignores_order_and_is_never_negative(xy, seed, radius_m):
    task = ArcTask(radius_m)
    xy = np.array(xy)
    shuffled = xy[np.random.default_rng(seed).permutation(len(xy))]
    eps_m = rms_error_m(task, xy)
    assert eps_m >= 0.0
    assert rms_error_m(task, shuffled) == pytest.approx(eps_m, rel=1e-12, abs=1e-15)


@PROPERTY
@given(xy=paths, radius_m=st.floats(0.2, 1.5), sector_rad=st.floats(0.1, math.pi))
def test_error_is_the_distance_to_the_arc_within_half_a_sample(xy, radius_m, sector_rad):
    task = ArcTask(radius_m, sector_rad)
    xy = np.array(xy)
    sampled = error_along_path_m(task, xy)
    exact = exact_arc_distance_m(task, xy)
    assert np.all(sampled >= exact - 1e-12)
    assert np.all(sampled <= exact + ARC_SPACING_M / 2 + 1e-12)


@pytest.mark.parametrize("radius_m, sector_rad", [(0.45, math.pi / 2), (0.9, math.pi / 2), (0.6, math.pi),
                                                   (0.3, 0.3)])
def test_the_nearest_sample_is_the_one_a_tree_finds_bit_for_bit(radius_m, sector_rad):
    # the error measures each position against the nearest arc sample found next to its swept
    # angle (or at an end); a k-d tree over all samples must find the same distance, to the bit,
    # for positions on, near and far from the arc, outside the sector and at its centre
    from scipy.spatial import cKDTree

    task = ArcTask(radius_m, sector_rad)
    rng = np.random.default_rng(13)
    s = rng.uniform(-0.5, sector_rad + 0.5, 40_000)
    rho = radius_m * (1.0 + rng.standard_normal(s.size) * np.repeat([1e-3, 1e-2, 0.1, 1.0], s.size // 4))
    xy = np.column_stack((rho * np.sin(s), radius_m - rho * np.cos(s)))
    xy[:50] = [0.0, radius_m] + rng.normal(0.0, 1e-4 * radius_m, (50, 2))  # at the centre
    tree_m, _ = cKDTree(task.points()).query(xy)
    assert np.array_equal(error_along_path_m(task, xy), tree_m)


@PROPERTY
@given(radius_m=st.floats(0.05, 2.0), sector_rad=st.floats(0.01, math.pi))
def test_the_arc_itself_scores_zero(radius_m, sector_rad):
    task = ArcTask(radius_m, sector_rad)
    assert rms_error_m(task, task.points()) < 1e-9
    # and it completes, with the whole sector swept
    metrics = arc_metrics(task, task.points())
    assert metrics.completed
    assert metrics.swept_angle_rad == pytest.approx(sector_rad, abs=1e-12)


# --- path length and resampling -----------------------------------------------------------------


@pytest.mark.parametrize("radius_m", STUDY_RADII_M)
def test_length_of_a_quarter_circle(radius_m):
    task = ArcTask(radius_m)
    # chord shortening is L (ds)^2 / 24: 1e-10 of a metre at 10^5 samples
    assert path_length_m(concentric_arc(task, radius_m, samples=100_001)) == pytest.approx(
        radius_m * math.pi / 2, abs=1e-6)
    assert path_length_m([[0.3, 0.4]]) == 0.0


def test_resampling_a_straight_line_keeps_its_length_and_end():
    start, end = np.array([0.1, -0.2]), np.array([0.73, 0.41])
    xy = start + np.linspace(0.0, 1.0, 937)[:, None] * (end - start)
    length_m = float(np.linalg.norm(end - start))
    resampled = resample_path(xy, 5e-3)
    assert tuple(resampled[-1]) == tuple(end)
    np.testing.assert_array_equal(resampled[0], start)
    assert path_length_m(resampled) == pytest.approx(length_m, rel=1e-12)
    steps = np.hypot(*np.diff(resampled, axis=0).T)
    np.testing.assert_allclose(steps[:-1], 5e-3, rtol=1e-9)
    assert 0.0 < steps[-1] <= 5e-3 * (1 + 1e-9)
    assert len(resampled) == math.ceil(length_m / 5e-3) + 1


def test_resampling_a_path_at_rest_and_a_spacing_longer_than_the_path():
    at_rest = np.tile([0.2, 0.3], (50, 1))
    np.testing.assert_array_equal(resample_path(at_rest, 5e-3), [[0.2, 0.3], [0.2, 0.3]])
    short = np.array([[0.0, 0.0], [1e-3, 0.0], [1e-3, 2e-3]])
    np.testing.assert_array_equal(resample_path(short, 5e-3), [[0.0, 0.0], [1e-3, 2e-3]])


@pytest.mark.parametrize("radius_m", STUDY_RADII_M)
def test_resampling_removes_the_length_capture_noise_adds(radius_m):
    task = ArcTask(radius_m)
    arc = task.points(1e-3)  # a 1 mm-sampled path, like a slow rover captured at 100 Hz
    true_m = task.length_m
    raw, resampled = [], []
    for seed in range(20):
        noisy = arc + np.random.default_rng(seed).normal(0.0, CAPTURE_SIGMA_M, arc.shape)
        raw.append(path_length_m(noisy) / true_m - 1.0)
        resampled.append(path_length_m(resample_path(noisy, 5e-3)) / true_m - 1.0)
        assert tuple(resample_path(noisy, 5e-3)[-1]) == tuple(noisy[-1])
    # noise sigma per axis on steps of h adds sigma^2 / h^2 to the length: 1 % here (one capture
    # scatters by about ±0.1 %, so the mean over 20 is checked), and 0.04 % at 5 mm
    spacing_m = task.length_m / (len(arc) - 1)
    assert np.mean(raw) == pytest.approx((CAPTURE_SIGMA_M / spacing_m) ** 2, rel=0.1)
    assert min(raw) > 0.005
    assert max(np.abs(resampled)) < 0.005


# --- energy per distance and the metrics record -------------------------------------------------


def test_energy_per_distance_units():
    assert energy_per_distance_J_per_m(184.0, 1.0) == 184.0
    assert energy_per_distance_J_per_m(184.0, 0.5) == 368.0
    assert energy_per_distance_J_per_m(184.0, 0.0) == math.inf
    assert energy_per_distance_J_per_m(0.0, 0.0) == math.inf
    for bad in (-1.0, math.nan, math.inf, "1"):
        with pytest.raises(InputError, match="distance"):
            energy_per_distance_J_per_m(184.0, bad)
    with pytest.raises(InputError, match="energy"):
        energy_per_distance_J_per_m(math.nan, 1.0)


def test_arc_metrics_of_a_run():
    task = ArcTask(0.6)
    xy = concentric_arc(task, 0.61)
    metrics = arc_metrics(task, xy, energy_mech_J=50.0, energy_elec_J=184.0)
    assert isinstance(metrics, ArcMetrics)
    distance_m = 0.61 * math.pi / 2
    assert metrics.distance_m == pytest.approx(distance_m, rel=1e-6)
    assert metrics.e_dist_mech_J_per_m == pytest.approx(50.0 / distance_m, rel=1e-6)
    assert metrics.e_dist_elec_J_per_m == pytest.approx(184.0 / distance_m, rel=1e-6)
    assert metrics.eps_rms_m == pytest.approx(0.01, abs=1e-6)
    assert metrics.eps_rms_rel == metrics.eps_rms_m / 0.6
    assert metrics.completed
    assert metrics.swept_angle_rad == pytest.approx(math.pi / 2, abs=1e-12)
    assert metrics.path_spacing_m is None
    assert arc_metrics(task, xy).e_dist_elec_J_per_m is None
    # the measured-path variant resamples for the distance only
    measured = arc_metrics(task, xy, energy_elec_J=184.0, path_spacing_m=5e-3)
    assert measured.path_spacing_m == 5e-3
    assert measured.eps_rms_m == metrics.eps_rms_m
    assert measured.distance_m == pytest.approx(distance_m, rel=1e-4)


def test_a_half_finished_run_and_a_stuck_rover():
    task = ArcTask(0.6)
    half = concentric_arc(task, 0.6)[:1250]
    metrics = arc_metrics(task, half)
    assert not metrics.completed
    assert metrics.swept_angle_rad == pytest.approx(math.pi / 4, rel=1e-3)
    stuck = arc_metrics(task, np.zeros((3000, 2)), energy_mech_J=12.0, energy_elec_J=90.0)
    assert stuck.distance_m == 0.0
    assert stuck.e_dist_mech_J_per_m == math.inf and stuck.e_dist_elec_J_per_m == math.inf
    assert stuck.eps_rms_m == 0.0  # why selection requires completion (SPEC §7)
    assert not stuck.completed


def test_completion_follows_the_swept_angle_continuously():
    task = ArcTask(0.6)
    # a rover that reverses around the centre the wrong way: its angle falls through -pi/2 to -3
    # rad, which atan2 alone would read as +3.28 rad, past the sector
    s = np.linspace(0.0, -3.5, 500)
    backwards = np.column_stack((0.6 * np.sin(s), 0.6 - 0.6 * np.cos(s)))
    metrics = arc_metrics(task, backwards)
    assert not metrics.completed
    assert metrics.swept_angle_rad == pytest.approx(-3.5, abs=1e-9)
    # a fixed-duration run that passed the end of the sector still completed it
    s = np.linspace(0.0, math.pi / 2 + 0.3, 500)
    overshoot = np.column_stack((0.6 * np.sin(s), 0.6 - 0.6 * np.cos(s)))
    assert arc_metrics(task, overshoot).completed


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize("radius_m", [0.0, -0.6, math.nan, math.inf, "0.6", True, None])
def test_bad_radius(radius_m):
    with pytest.raises(InputError, match="radius_m"):
        ArcTask(radius_m)


@pytest.mark.parametrize("xy", [
    np.zeros((10, 3)),
    np.zeros(2),
    np.zeros((0, 2)),
    np.zeros((4, 2, 1)),
    [[0.0, math.nan]],
    [["a", "b"]],
])
def test_bad_positions(xy):
    task = ArcTask(0.6)
    for function in (lambda p: rms_error_m(task, p), lambda p: error_along_path_m(task, p), path_length_m,
                     lambda p: resample_path(p, 5e-3), lambda p: arc_metrics(task, p)):
        with pytest.raises(InputError, match="xy"):
            function(xy)


@pytest.mark.parametrize("spacing_m", [0.0, -1e-3, math.nan])
def test_bad_spacing(spacing_m):
    task = ArcTask(0.6)
    xy = concentric_arc(task, 0.6, samples=10)
    for function in (task.points, lambda h: resample_path(xy, h), lambda h: rms_error_m(task, xy, h)):
        with pytest.raises(InputError, match="spacing_m"):
            function(spacing_m)


def test_bad_speeds():
    task = ArcTask(0.6)
    with pytest.raises(InputError, match="rim_speed"):
        task.nominal_duration_s(0.0)
    with pytest.raises(InputError, match="ref_rpm"):
        task.default_t_max_s(-6, 0.06)
    with pytest.raises(InputError, match="wheel_radius"):
        task.default_t_max_s(6, math.nan)


@pytest.mark.parametrize("rpm", [6.0, 0.2, 1.2, 7.2, 600.0])
@pytest.mark.parametrize("radius_m", [0.45, 0.6, 0.9])
def test_t_max_is_defined_once_with_the_simulators_arithmetic(rpm, radius_m):
    """simulate's default T_max is ArcTask.default_t_max_s, bit for bit the arithmetic the
    simulator has always used: rpm times the constant 2 pi / 60 (rpm * 2 pi / 60 left to right
    differs in the last bit for 0.2, 1.2 and many more), 2 R sector / rim."""
    from sandsteer.rover.simulate import Command, default_duration_s

    task = ArcTask(radius_m)
    rim = rpm * (2.0 * math.pi / 60.0) * 0.06
    expected = 2.0 * task.radius_m * task.sector_rad / rim
    assert task.default_t_max_s(rpm, 0.06) == expected
    assert default_duration_s(task, Command(wheel_rpm=(-rpm, 1.0, 1.0, 1.0)), 0.06) == expected
