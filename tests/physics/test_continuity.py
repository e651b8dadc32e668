"""Issue 12's "Done when" for continuity (SPEC §4 step 3): with the default leading ramp the wheel
wrench is continuous in the direction of motion, the sharp rule (theta_0 = 0) keeps today's jump,
and a rolling wheel's vertical force changes little over one 2 ms step. The measurements behind
the default theta_0 are benchmarks/force_continuity.py's."""

import dataclasses
import json
import math

import numpy as np
import pytest

from sandsteer.cli import main
from sandsteer.force import PreparedWheel, WheelState, evaluate_wrench
from sandsteer.geometry.wheels import SmoothWheel, SpiralWheel
from sandsteer.terrain.media import DEFAULT_LEADING_RAMP_DEG, PRESETS

SAND = PRESETS["quartz_sand"]
SHARP = dataclasses.replace(SAND, leading_ramp_deg=0.0)
OMEGA = 6.0 * 2.0 * math.pi / 60.0  # 6 RPM
TAN_0_01_DEG = math.tan(math.radians(0.01))


@pytest.fixture(scope="module")
def wheels():
    return {"smooth": PreparedWheel.from_mesh(SmoothWheel().mesh()),
            "spiral": PreparedWheel.from_mesh(SpiralWheel().mesh())}


def _wrench(wheel, medium, sinkage_m, rolling, slip_angle_tan):
    omega, vx = (OMEGA, 0.8 * OMEGA * wheel.outer_radius_m) if rolling else (0.0, 0.010)
    state = WheelState.from_sinkage(wheel, sinkage_m, 0.0, omega, (vx, slip_angle_tan * vx, 0.0))
    w = evaluate_wrench(wheel, state, medium)
    return np.array(w.force_N), np.array(w.moment_Nm)


def _changes(wheel, medium, sinkage_m, rolling, tan=TAN_0_01_DEG):
    """(jump, lateral) of F over |F| and of M over |M|, largest component: the even part
    (W(+a) + W(-a))/2 - W(0) of the change between slip angle 0 and +-a, and the odd part
    (W(+a) - W(-a))/2."""
    f0, m0 = _wrench(wheel, medium, sinkage_m, rolling, 0.0)
    fp, mp = _wrench(wheel, medium, sinkage_m, rolling, tan)
    fm, mm = _wrench(wheel, medium, sinkage_m, rolling, -tan)
    nf, nm = np.linalg.norm(f0), np.linalg.norm(m0)
    jump = np.abs((fp + fm) / 2 - f0).max() / nf, np.abs((mp + mm) / 2 - m0).max() / nm
    lateral = np.abs((fp - fm) / 2) / nf, np.abs((mp - mm) / 2) / nm
    total = max(np.abs(fp - f0).max(), np.abs(fm - f0).max()) / nf, max(np.abs(mp - m0).max(),
                                                                        np.abs(mm - m0).max()) / nm
    return jump, lateral, total


@pytest.mark.parametrize("rolling", [False, True], ids=["locked", "rolling"])
@pytest.mark.parametrize("name", ["smooth", "spiral"])
def test_wrench_is_continuous_in_the_slip_angle(wheels, name, rolling):
    """Between slip angle 0 and +-0.01 deg, at 8, 14 and 20 mm: every component of F changes by
    at most 0.1 % of |F|, and M by at most 0.1 % of |M| but for the rolling spiral wheel's smooth
    lateral response (a roll moment up to 0.14 % of |M| per 0.01 deg, linear in the angle:
    halving the angle halves it, as no switch would); the jump part stays within 0.1 % in all."""
    wheel = wheels[name]
    for sinkage in (0.008, 0.014, 0.020):
        jump, lateral, total = _changes(wheel, SAND, sinkage, rolling)
        assert max(jump) <= 1e-3, (sinkage, jump)
        assert total[0] <= 1e-3, (sinkage, total)
        if name == "spiral" and rolling:
            _, half, _ = _changes(wheel, SAND, sinkage, rolling, math.tan(math.radians(0.005)))
            for whole, halved in zip(lateral, half):
                big = whole > 1e-3 * 1e-3  # components that respond at all
                assert big.any()
                assert halved[big] == pytest.approx(whole[big] / 2, rel=0.05)
        else:
            assert total[1] <= 1e-3, (sinkage, total)


@pytest.mark.parametrize("rolling", [False, True], ids=["locked", "rolling"])
@pytest.mark.parametrize("name", ["smooth", "spiral"])
def test_sharp_rule_keeps_the_jump(wheels, name, rolling):
    """theta_0 = 0 is the published rule: faces parallel to the motion switch on whole as soon as
    the wheel moves sideways (measured here: 1.8-7.4 % of |F|, 4.9-45 % of |M|)."""
    jump, _, _ = _changes(wheels[name], SHARP, 0.014, rolling)
    assert max(jump) > 0.01


def _force_cli(capsys, *argv):
    assert main(["force", *map(str, argv), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_force_command_sharp_jump_and_default_continuity(capsys):
    """The issue's case: a locked smooth wheel at 14 mm dragged at 10 mm/s. The sharp rule gives
    today's F_x = -4.488 N straight and -5.038 N at 0.01 deg (one flat side face switching on)
    with the centroid rule, the issue's; the default ramp (and quadrature) changes every
    component by at most 0.1 % of |F|."""
    base = ["--wheel", "smooth", "--sinkage-mm", 14, "--rpm", 0, "--vx-mm-s", 10, "--vz-mm-s", 0, "--no-dynamic"]
    sharp = ["--leading-ramp-deg", 0, "--quadrature", "centroid"]
    straight = _force_cli(capsys, *base, "--vy-mm-s", 0, *sharp)
    skewed = _force_cli(capsys, *base, "--vy-mm-s", 0.00175, *sharp)
    assert straight["force_N"][0] == pytest.approx(-4.488359242378651, rel=1e-12)
    assert skewed["force_N"][0] == pytest.approx(-5.038001939013608, rel=1e-12)
    straight = _force_cli(capsys, *base, "--vy-mm-s", 0)
    skewed = _force_cli(capsys, *base, "--vy-mm-s", 0.00175)
    assert straight["leading_ramp_deg"] == DEFAULT_LEADING_RAMP_DEG
    f0, f1 = np.array(straight["force_N"]), np.array(skewed["force_N"])
    m0, m1 = np.array(straight["moment_Nm"]), np.array(skewed["moment_Nm"])
    assert np.abs(f1 - f0).max() <= 1e-3 * np.linalg.norm(f0)
    assert np.abs(m1 - m0).max() <= 1e-3 * np.linalg.norm(m0)


@pytest.mark.parametrize("quadrature", ["centroid", "clipped"])
def test_rolling_wheel_force_changes_little_over_one_step(wheels, quadrature):
    """The spiral wheel rolling at 6 RPM (slip 0.2), its centre 8 and 20 mm below the tip radius:
    over any 2 ms step of a lug pitch F_z changes by at most 1 % of its mean over the pitch.
    Measured: centroid 0.95 % and 0.28 %, clipped 0.78 % and 0.19 %, halving with a 1 ms step
    (a slope, not a jump). Against the local F_z the 8 mm case reads 2.6 % and 1.80 %: between
    lugs only the lug tips touch there and F_z falls to 0.05 N."""
    wheel = wheels["spiral"]
    step_rad = OMEGA * 0.002
    for sinkage in (0.008, 0.020):
        fz = []
        for k in range(int(2.0 * math.pi / 6 / step_rad) + 2):
            state = dataclasses.replace(WheelState.rolling(wheel, 0.0, 6.0, 0.2, k * step_rad),
                                        centre_z_m=wheel.outer_radius_m - sinkage)
            fz.append(evaluate_wrench(wheel, state, SAND, quadrature=quadrature).force_N[2])
        fz = np.array(fz)
        assert np.abs(np.diff(fz)).max() <= 0.01 * fz.mean(), sinkage
