"""Rover dynamics on sand (SPEC §5–§7): scenario tests that check physics.

Most scenarios use a coarser spiral wheel (segment 3 mm, 8 slices; 4.6k triangles) to keep the
suite fast, the step-size convergence tests one coarser still (STEP_ROVER); the regression
snapshots (tests/regression) use the default wheel.
"""

import dataclasses
import math

import numpy as np
import pytest

from sandsteer.geometry.wheels import SpiralWheel
from sandsteer.integration import DEFAULT_INTEGRATION, STUDY_INTEGRATION
from sandsteer.rover.simulate import (GROUPS, Command, SimulationSettings, prepare_wheels, probe_wheels,
                                      simulate, static_equilibrium)
from sandsteer.rover.spec import RoverSpec
from sandsteer.task import ArcTask
from sandsteer.terrain.media import PRESETS

SAND = PRESETS["quartz_sand"]
COARSE = RoverSpec(wheel=SpiralWheel(segment_mm=3.0, slices=8))
#: The study's integration (semi-implicit Euler at 2 ms behind the 10 ms contact low-pass), as
#: settings; the tests without it run the default (linearly implicit Euler at 5 ms).
STUDY = dataclasses.asdict(STUDY_INTEGRATION)


@pytest.fixture(scope="module")
def wheels():
    return prepare_wheels(COARSE)


def _run(wheels, command, duration=None, radius=0.6, equilibrium=None, rover=COARSE, **settings):
    s = SimulationSettings(duration_s=duration, stop_at_sector=duration is None, **settings)
    return simulate(rover, SAND, command, ArcTask(radius), s, wheels=wheels, equilibrium=equilibrium)


@pytest.mark.parametrize("quadrature", ["centroid", "clipped"])
def test_symmetric_straight_drive_does_not_yaw_or_drift(wheels, quadrature):
    r = _run(wheels, Command((0.0, 0.0), (6.0,) * 4), duration=10.0, quadrature=quadrature)
    t = r.trajectory
    assert r.summary["status"] == "ok"
    assert t["x_m"][-1] > 0.2  # it drives forward
    assert np.max(np.abs(t["heading_rad"])) < 1e-9
    assert np.max(np.abs(t["y_m"])) < 1e-9


def test_reversing_all_speeds_drives_backward(wheels):
    r = _run(wheels, Command((0.0, 0.0), (-6.0,) * 4), duration=10.0)
    assert r.summary["status"] == "ok"
    assert r.trajectory["x_m"][-1] < -0.2


def test_faster_right_wheels_turn_left(wheels):
    r = _run(wheels, Command((0.0, 0.0), (4.0, 8.0, 4.0, 8.0)), duration=10.0)
    assert r.summary["status"] == "ok"
    assert r.trajectory["heading_rad"][-1] > math.radians(10)
    assert r.trajectory["y_m"][-1] > 0.01


def test_static_equilibrium_carries_the_weight_with_the_rear_wheels_loaded_more(wheels):
    eq = static_equilibrium(COARSE, wheels, SAND)
    assert sum(eq.load_N) == pytest.approx(COARSE.mass_kg * 9.81, rel=1e-6)
    assert eq.load_N[2] > eq.load_N[0] and eq.load_N[3] > eq.load_N[1]
    assert eq.sinkage_m[2] > eq.sinkage_m[0]
    assert eq.roll_rad == 0.0  # the default rover is its own mirror image


def test_equilibrium_moves_with_the_centre_of_mass(wheels):
    rear = static_equilibrium(COARSE, wheels, SAND)
    front = static_equilibrium(dataclasses.replace(COARSE, com_x_m=0.03), wheels, SAND)
    assert front.load_N[0] > front.load_N[2]
    assert front.sinkage_m[0] > rear.sinkage_m[0]


def test_dropped_rover_falls_ballistically_until_contact(wheels):
    eq = static_equilibrium(COARSE, wheels, SAND)
    height = 0.02
    dropped = dataclasses.replace(eq, com_z_m=eq.com_z_m + height)
    r = _run(wheels, Command((0.0, 0.0), (0.0,) * 4), duration=1.0, equilibrium=dropped, **STUDY)
    t, z = r.trajectory["time_s"], r.trajectory["z_m"]
    # free fall: semi-implicit Euler gives z_n = z_0 - g dt^2 n (n + 1) / 2 exactly (the
    # default's linearly implicit step in the air: test_in_the_air_the_linearly_implicit_...)
    dt = STUDY["dt_s"]
    n = np.round(t / dt)
    free = dropped.com_z_m - 9.81 * dt**2 * n * (n + 1) / 2
    contact = np.argmax(np.abs(z - free) > 1e-12)
    assert contact > 0
    # contact happens when the lowest wheel point reaches the surface: about sqrt(2 h / g)
    assert t[contact] == pytest.approx(math.sqrt(2 * (height + min(eq.sinkage_m)) / 9.81), abs=0.03)
    assert np.allclose(z[:contact], free[:contact], atol=1e-12, rtol=0)


STILL = Command((0.0, 0.0), (0.0,) * 4)


def test_a_rover_set_down_with_wheels_still_stays_at_the_static_sinkage(wheels):
    """Set down at the solved static pose, wheels still, for 5 s: no drift at all (x, y and
    heading exactly as started) and no vertical oscillation (bound: 1 nm; measured 0), the run
    ends ok, without chatter. A pose pushed 0.5 mm deeper stays where it is too: sand at rest
    is plastic and does not push the rover back up."""
    eq = static_equilibrium(COARSE, wheels, SAND)
    for offset in (0.0, -0.0005):
        r = _run(wheels, STILL, duration=5.0, equilibrium=dataclasses.replace(eq, com_z_m=eq.com_z_m + offset))
        t = r.trajectory
        assert r.summary["status"] == "ok"
        assert np.all(t["x_m"] == 0.0) and np.all(t["y_m"] == 0.0) and np.all(t["heading_rad"] == 0.0)
        assert np.abs(t["z_m"] - (eq.com_z_m + offset)).max() <= 1e-9


def test_a_rover_released_just_above_its_static_pose_sinks_and_comes_to_rest(wheels):
    """Released 0.5 mm above the static pose (wheels in the sand but not carried), it sinks
    until the sand carries it, overshooting the static sinkage (the sand yields plastically:
    no rebound), then rests exactly: the last second is motionless, and the lugs' sideways
    push while it sank moved it by about a millimetre (under 2 mm)."""
    eq = static_equilibrium(COARSE, wheels, SAND)
    r = _run(wheels, STILL, duration=3.0, equilibrium=dataclasses.replace(eq, com_z_m=eq.com_z_m + 0.0005))
    t = r.trajectory
    assert r.summary["status"] == "ok"
    late = t["time_s"] >= 2.0
    for key in ("x_m", "y_m", "z_m", "heading_rad"):
        assert np.ptp(t[key][late]) == 0.0, key
    assert -0.005 < t["z_m"][-1] - eq.com_z_m < 0.0
    assert math.hypot(t["x_m"][-1], t["y_m"][-1]) < 2e-3


def test_without_the_rest_hold_a_parked_rover_creeps(wheels):
    """Why the hold exists (kernels.rover.parked): on the raw resistive forces at rest the
    chevron lugs push the parked rover along and it keeps sinking. With the study's step the
    micro-motion flips the vertical force step to step until the chatter test stops the run;
    the default's linearly implicit step damps that flipping, and the rover creeps 2 mm and
    sinks 4 mm in the 5 s (measured)."""
    study = _run(wheels, STILL, duration=5.0, rest_hold_m_s=0.0, **STUDY)
    assert study.summary["status"].startswith("failed: contact chatter")
    default = _run(wheels, STILL, duration=5.0, rest_hold_m_s=0.0)
    assert default.summary["status"] == "ok"
    for r in (study, default):
        t = r.trajectory
        assert abs(t["x_m"][-1]) > 1e-3
        assert t["z_m"][-1] < t["z_m"][0] - 1e-3


def test_energy_is_positive_and_electrical_exceeds_mechanical(wheels):
    r = _run(wheels, Command((7.0, 12.0), (6.0, 7.2, 4.8, 7.2)))
    s, t = r.summary, r.trajectory
    assert s["status"] == "ok" and s["completed"]
    assert s["energy_mech_J"] > 0 and s["energy_elec_J"] > s["energy_mech_J"]
    assert np.all(t["mech_power_W"] >= 0) and np.all(t["elec_power_W"] >= t["mech_power_W"])
    # E_dist = E / L with L the CoM path length (SPEC §7)
    xy = np.column_stack([t["x_m"], t["y_m"]])
    length = np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1))
    assert s["distance_m"] == pytest.approx(length, rel=1e-12)
    assert s["e_dist_elec_J_per_m"] == pytest.approx(s["energy_elec_J"] / length, rel=1e-12)
    # the sampled electrical power is the motor model's, from the sampled drive torques
    from sandsteer.rover.motor import total_mechanical_power, total_supply_power

    torque = np.column_stack([t[f"{w}_drive_torque_Nm"] for w in ("fl", "fr", "rl", "rr")])
    speed = np.array([6.0, 7.2, 4.8, 7.2]) * 2 * math.pi / 60
    assert t["elec_power_W"] == pytest.approx(total_supply_power(COARSE.motor, torque, speed), rel=1e-9)
    assert t["mech_power_W"] == pytest.approx(total_mechanical_power(torque, speed), rel=1e-9)
    # the power integral, from the 100 Hz samples, matches the energy integrated every step
    assert np.sum(t["elec_power_W"][:-1] * np.diff(t["time_s"])) == pytest.approx(s["energy_elec_J"], rel=0.01)


def test_same_inputs_give_bit_identical_trajectories(wheels):
    a = _run(wheels, Command((7.0, 12.0), (6.0, 7.2, 4.8, 7.2)), duration=5.0)
    b = _run(wheels, Command((7.0, 12.0), (6.0, 7.2, 4.8, 7.2)), duration=5.0)
    for key in a.trajectory:
        assert np.array_equal(a.trajectory[key], b.trajectory[key]), key


def test_raw_contact_at_2_ms_chatters_and_is_reported(wheels):
    """SPEC §5 stiffness warning: plain semi-implicit Euler on the raw forces at 2 ms locks
    into chatter; the run fails with that reason instead of returning garbage."""
    r = _run(wheels, Command((7.0, 12.0), (6.0, 7.2, 4.8, 7.2)), **{**STUDY, "contact_filter_s": 0.0})
    assert r.summary["status"].startswith("failed: contact chatter")


#: The step-size tests' rover, on a coarser wheel still (segment 4.5 mm, 6 slices; 2.7k
#: triangles), for their reference at dt = 0.25 ms takes eight times the steps of a default run
#: and most of this file's time. SPEC §5's criteria compare two integrations of one wheel on one
#: sand, so they hold the time integration to account on any mesh of the wheel. Measured on this
#: one, every deviation from the reference is that of the 4.6k-triangle wheel to within 0.13
#: percentage points (the largest: +0.55 % for the default on G3's mechanical E_dist, against
#: +0.54 %; 0.10 % and 0.12 % for the larger steps, against 0.09 % and 0.10 %), each as far
#: inside its tolerance as there; the file's CPU time falls by about 30 s.
STEP_ROVER = RoverSpec(wheel=SpiralWheel(segment_mm=4.5, slices=6))


@pytest.fixture(scope="module")
def step_wheels():
    return prepare_wheels(STEP_ROVER)


@pytest.fixture(scope="module")
def fine_run(step_wheels):
    """The reference of SPEC §5's convergence criteria: the same run at dt = 0.25 ms with no
    remedy (raw contact, semi-implicit Euler), computed once per group and model."""
    runs = {}

    def fine(group, model):
        if (group, model) not in runs:
            radius, steer, rpm = GROUPS[group]
            runs[group, model] = _run(step_wheels, Command(steer, rpm), radius=radius, rover=STEP_ROVER, dt_s=0.00025,
                                      contact_filter_s=0.0, integrator="semi-implicit", jacobian_every=1,
                                      model=model).summary
        return runs[group, model]

    return fine


CONVERGED = ("eps_rms_m", "e_dist_elec_J_per_m", "e_dist_mech_J_per_m")


@pytest.mark.parametrize("model", ["drfm", "rft3d"])
@pytest.mark.parametrize("group", ["G3", "G6"])
def test_contact_filter_is_converged_against_small_steps(step_wheels, fine_run, group, model):
    """SPEC §5: the study's integration (2 ms behind the 10 ms contact low-pass, --study-step)
    keeps eps_RMS and both E_dist within 2 % of the same run at dt = 0.25 ms with no remedy
    (measured: within 0.55 % for both models, on STEP_ROVER's wheel as on the 4.6k-triangle
    one)."""
    radius, steer, rpm = GROUPS[group]
    default = _run(step_wheels, Command(steer, rpm), radius=radius, rover=STEP_ROVER, model=model, **STUDY).summary
    fine = fine_run(group, model)
    assert default["status"] == fine["status"] == "ok"
    for key in CONVERGED:
        assert default[key] == pytest.approx(fine[key], rel=0.02), key


#: SPEC §5 "Step size": the larger step, linearly implicit Euler at 5 ms on the raw contact with
#: the wrench's velocity sensitivity refreshed every 8 steps from probes of the coarse mesh (the
#: wheel at half its resolution each way) with the centroid rule: the default integration.
LARGE_STEP = {"dt_s": 0.005, "contact_filter_s": 0.0, "integrator": "linearly-implicit", "jacobian_every": 8,
              "jacobian_mesh": "coarse-centroid"}
assert LARGE_STEP == dataclasses.asdict(DEFAULT_INTEGRATION)


@pytest.mark.parametrize("model", ["drfm", "rft3d"])
@pytest.mark.parametrize("group", ["G3", "G6"])
def test_linearly_implicit_large_steps_are_converged_against_small_steps(step_wheels, fine_run, group, model):
    """SPEC §5 "Step size": larger steps must keep eps_RMS within 1 % and both E_dist within
    0.3 % of the same run at dt = 0.25 ms with no remedy. Measured on STEP_ROVER's wheel: within
    0.10 % (eps_RMS) and 0.12 % (E_dist) (on the 4.6k-triangle wheel 0.09 % and 0.10 %); the
    study's low-pass misses the 0.3 % on mechanical E_dist of G3 (+0.55 %; +0.54 % on the
    4.6k-triangle wheel, and there +0.63 % at 5 ms), which is why it is not the larger-step
    remedy, and why this is the default."""
    radius, steer, rpm = GROUPS[group]
    large = _run(step_wheels, Command(steer, rpm), radius=radius, rover=STEP_ROVER, model=model, **LARGE_STEP).summary
    fine = fine_run(group, model)
    assert large["status"] == fine["status"] == "ok"
    assert large["steps"] < fine["steps"] / 19
    assert large["eps_rms_m"] == pytest.approx(fine["eps_rms_m"], rel=0.01)
    assert large["e_dist_elec_J_per_m"] == pytest.approx(fine["e_dist_elec_J_per_m"], rel=0.003)
    assert large["e_dist_mech_J_per_m"] == pytest.approx(fine["e_dist_mech_J_per_m"], rel=0.003)


#: A wheel finer than the coarse probe mesh's floor (2.5 mm, 10 slices; 13,780 triangles), on
#: which the default's probes take that mesh (6,372 triangles) instead of the run's; its side
#: rings and steep faces those of the 23,240-triangle wheel the probes were measured on.
FINER = RoverSpec(wheel=SpiralWheel(segment_mm=1.5, slices=12, side_factor=3, steep_factor=0.5))


def test_coarse_jacobian_probes_are_converged_against_small_steps():
    """SPEC §5 "Step size" with the default's probes on a mesh apart from the run's (the wheel
    at half its resolution each way): G3 keeps eps_RMS within 1 % and both E_dist within 0.3 %
    of the same run at 0.25 ms with no remedy, as the probes of the run's own mesh do (measured
    on the default 23,240-triangle wheel for G1-G6, LS1 and rft3d G3/G6: the two differ by at
    most 0.02 % of eps_RMS, README "Simulating the rover")."""
    radius, steer, rpm = GROUPS["G3"]
    wheels = prepare_wheels(FINER)
    assert probe_wheels(FINER, wheels, LARGE_STEP["jacobian_mesh"])[1]
    large = _run(wheels, Command(steer, rpm), radius=radius, rover=FINER, **LARGE_STEP).summary
    fine = _run(wheels, Command(steer, rpm), radius=radius, rover=FINER, dt_s=0.00025, contact_filter_s=0.0,
                integrator="semi-implicit", jacobian_every=1).summary
    assert large["status"] == fine["status"] == "ok"
    assert large["jacobian_triangles_per_wheel"] == 6372
    assert large["eps_rms_m"] == pytest.approx(fine["eps_rms_m"], rel=0.01)
    assert large["e_dist_elec_J_per_m"] == pytest.approx(fine["e_dist_elec_J_per_m"], rel=0.003)
    assert large["e_dist_mech_J_per_m"] == pytest.approx(fine["e_dist_mech_J_per_m"], rel=0.003)


def test_coarse_centroid_probes_take_the_centroid_rule_only_apart_from_the_run_s_mesh():
    """The default's probes on the coarse mesh evaluate it with the centroid rule: the run's
    own numbers then differ from probes with the run's (clipped) rule, by far less than SPEC §5
    allows; on a wheel at the floor the probes are the run's mesh, with its rule."""
    radius, steer, rpm = GROUPS["G3"]
    wheels = prepare_wheels(FINER)
    runs = {mesh: _run(wheels, Command(steer, rpm), radius=radius, rover=FINER, duration=0.5,
                       **dict(LARGE_STEP, jacobian_mesh=mesh)).summary for mesh in ("coarse", "coarse-centroid")}
    assert runs["coarse-centroid"]["jacobian_quadrature"] == "centroid"
    assert runs["coarse"]["jacobian_quadrature"] == runs["coarse"]["quadrature"] == "clipped"
    a, b = runs["coarse"], runs["coarse-centroid"]
    assert a["energy_mech_J"] != b["energy_mech_J"] and b["energy_mech_J"] == pytest.approx(a["energy_mech_J"], rel=1e-3)
    at_floor = _run(prepare_wheels(COARSE), Command(steer, rpm), radius=radius, duration=0.1, **LARGE_STEP).summary
    assert at_floor["jacobian_quadrature"] == at_floor["quadrature"]


def test_a_step_too_large_for_the_linearly_implicit_update_is_caught_as_chatter(wheels):
    """SPEC §5: the chatter detector still guards what the implicit update cannot carry: at
    10 ms with the sensitivity refreshed every 16 steps, G3 locks into chatter (measured: the
    run stops at 2.0 s, when the detector starts judging) instead of returning garbage."""
    radius, steer, rpm = GROUPS["G3"]
    r = _run(wheels, Command(steer, rpm), radius=radius, dt_s=0.01, contact_filter_s=0.0,
             integrator="linearly-implicit", jacobian_every=16)
    assert r.summary["status"].startswith("failed: contact chatter")
    assert r.summary["sim_time_s"] < 3.0


def test_in_the_air_the_linearly_implicit_step_is_the_semi_implicit_one(wheels):
    """Lifted 5 cm, the rover falls freely until contact: no sand force, no sensitivity,
    and the linearly implicit update reduces to semi-implicit Euler's exact free fall
    z_n = z_0 - g dt^2 n (n + 1) / 2 (to round-off) at its 5 ms step."""
    eq = static_equilibrium(COARSE, wheels, SAND)
    dropped = dataclasses.replace(eq, com_z_m=eq.com_z_m + 0.05)
    r = _run(wheels, STILL, duration=0.5, equilibrium=dropped, **LARGE_STEP)
    t, z = r.trajectory["time_s"], r.trajectory["z_m"]
    n = np.round(t / LARGE_STEP["dt_s"])
    free = dropped.com_z_m - 9.81 * LARGE_STEP["dt_s"] ** 2 * n * (n + 1) / 2
    contact = np.argmax(np.abs(z - free) > 1e-12)
    assert contact > 5
    assert np.allclose(z[:contact], free[:contact], atol=1e-12, rtol=0)
    assert np.all(z[contact:] > free[contact:])  # then the sand holds it up


def test_a_rover_that_sinks_while_driving_fails_with_the_reason(wheels):
    """Sand a tenth as stiff carries the rover at rest (33 mm static sinkage) but not
    rolling (about twice the static sinkage, SPEC §5)."""
    mud = SAND.with_overrides(zeta_N_per_m3=1e5, name="soft")
    s = SimulationSettings(duration_s=5.0, stop_at_sector=False)
    r = simulate(COARSE, mud, Command((0.0, 0.0), (6.0,) * 4), ArcTask(0.6), s, wheels=wheels)
    assert r.summary["status"] == "failed: a wheel centre sank below the surface"
    assert 0.5 < r.summary["sim_time_s"] < 5.0
    assert r.summary["initial_sinkage_m"] < COARSE.wheel_radius_m
    # the run returns what it has, up to the failure, rather than raising
    assert len(r.trajectory["time_s"]) > 1 and np.all(np.isfinite(r.trajectory["z_m"]))


def test_leaving_the_domain_stops_the_run(wheels):
    s = SimulationSettings(duration_s=20.0, stop_at_sector=False, domain_m=0.1)
    r = simulate(COARSE, SAND, Command((0.0, 0.0), (6.0,) * 4), ArcTask(0.6), s, wheels=wheels)
    assert r.summary["status"] == "failed: left the simulated domain"
    t = r.trajectory
    assert math.hypot(t["x_m"][-1], t["y_m"][-1]) > 0.1
    assert math.hypot(t["x_m"][-2], t["y_m"][-2]) <= 0.1 + 1e-3


def test_measured_sinkage_recovers_the_solved_pose(wheels):
    from sandsteer.rover.simulate import equilibrium_from_sinkage

    solved = static_equilibrium(COARSE, wheels, SAND)
    given = equilibrium_from_sinkage(COARSE, wheels, SAND, solved.sinkage_m)
    assert given.com_z_m == pytest.approx(solved.com_z_m, abs=1e-7)
    assert given.pitch_rad == pytest.approx(solved.pitch_rad, abs=1e-6)
    assert given.roll_rad == pytest.approx(solved.roll_rad, abs=1e-6)
    assert given.load_N == pytest.approx(solved.load_N, rel=1e-3)
    # deeper measured sinkage: the rover starts lower and the sand carries more than its weight
    deeper = equilibrium_from_sinkage(COARSE, wheels, SAND, [s + 0.002 for s in solved.sinkage_m])
    assert deeper.com_z_m == pytest.approx(solved.com_z_m - 0.002, abs=1e-6)
    assert sum(deeper.load_N) > COARSE.mass_kg * 9.81


def test_a_rover_that_cannot_move_has_no_energy_per_metre(wheels):
    """Held 5 cm above the sand for 0.02 s with the wheels still, it falls straight down:
    no horizontal path, so E_dist is null (JSON has no infinity), and the energy is still
    reported (the base load)."""
    eq = static_equilibrium(COARSE, wheels, SAND)
    r = _run(wheels, Command((0.0, 0.0), (0.0,) * 4), duration=0.02,
             equilibrium=dataclasses.replace(eq, com_z_m=eq.com_z_m + 0.05))
    s = r.summary
    assert s["distance_m"] == 0.0
    assert s["e_dist_elec_J_per_m"] is None and s["e_dist_mech_J_per_m"] is None
    assert s["energy_elec_J"] == pytest.approx(COARSE.motor.base_load_W * 0.02, rel=1e-9)
    import json

    json.loads(json.dumps(s), parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))


def test_sand_that_cannot_carry_the_rover_at_rest_is_reported(wheels):
    heavy = dataclasses.replace(COARSE, mass_kg=30.0)
    s = SimulationSettings(duration_s=5.0, stop_at_sector=False)
    r = simulate(heavy, PRESETS["glass_beads"], Command((0.0, 0.0), (6.0,) * 4), ArcTask(0.6), s,
                 wheels=prepare_wheels(heavy))
    assert r.summary["status"].startswith("failed: the sand cannot carry the rover at rest")
    assert r.summary["static_residual"] > 1e-6
    assert r.summary["steps"] == 0


@pytest.mark.parametrize("fine", [False, True], ids=["test wheel", "coarse probes"])
def test_mirrored_command_gives_the_mirrored_run(wheels, fine):
    """The rover is its own mirror image: steering (a, b) with speeds (FL, FR, RL, RR) and
    steering (-b, -a) with (FR, FL, RR, RL) drive mirror-image paths (y -> -y, heading ->
    -heading) with the same energy. Checks steering geometry, the mirrored right-hand mesh
    and every sign of the yaw dynamics at once; on a wheel finer than the coarse probe mesh's
    floor also that the probes' own mirrored mesh keeps the symmetry."""
    s = SimulationSettings(duration_s=6.0, stop_at_sector=False)
    task = ArcTask(0.6)
    rover = FINER if fine else COARSE
    wheels = prepare_wheels(FINER) if fine else wheels
    assert probe_wheels(rover, wheels, s.jacobian_mesh)[1] == fine
    a = simulate(rover, SAND, Command((7.0, 12.0), (6.0, 7.2, 4.8, 7.2)), task, s, wheels=wheels).trajectory
    b = simulate(rover, SAND, Command((-12.0, -7.0), (7.2, 6.0, 7.2, 4.8)), task, s, wheels=wheels,
                 allow_out_of_range=True).trajectory
    assert np.max(np.abs(a["heading_rad"])) > 0.05  # it does turn
    scale = np.max(np.abs(a["x_m"]))
    assert b["x_m"] == pytest.approx(a["x_m"], abs=1e-9 * scale)
    assert b["y_m"] == pytest.approx(-a["y_m"], abs=1e-9 * scale)
    assert b["heading_rad"] == pytest.approx(-a["heading_rad"], abs=1e-9)
    # the wheels are summed in another order: round-off, amplified by the abrupt contact switches
    assert b["elec_power_W"] == pytest.approx(a["elec_power_W"], rel=1e-6)


# --- per-wheel sinkage, slip ratio, slip angle, spin rate (trajectory columns) -----------------

WHEELS = ("fl", "fr", "rl", "rr")


def test_wheel_states_of_a_straight_drive(wheels):
    """Straight at 6 RPM on every wheel: no slip angle, the mirror-image wheels alike, a slip
    ratio within [0, 1] once the start's lurch is over (0.1 s) whose rolling speed
    (1 - s) omega r adds up to the distance driven, the sinkage at t = 0 the static one, and
    the sinkage the outer radius less the wheel centre's height: the lowest point lies between
    the lugs' root and tip circles, mostly within a millimetre of the tips."""
    r = _run(wheels, Command((0.0, 0.0), (6.0,) * 4), duration=5.0)
    t, s = r.trajectory, r.summary
    assert s["status"] == "ok"
    omega = 6.0 * 2 * math.pi / 60
    radius = COARSE.wheel_radius_m
    pitch, roll = math.radians(s["static_pitch_deg"]), math.radians(s["static_roll_deg"])
    tilt_z = np.array([-math.sin(pitch), math.cos(pitch) * math.sin(roll), math.cos(pitch) * math.cos(roll)])
    for i, w in enumerate(WHEELS):
        assert np.all(t[f"{w}_omega_rad_s"] == omega)
        assert np.max(np.abs(t[f"{w}_slip_angle_rad"])) < 1e-9
        slip = t[f"{w}_slip_ratio"]
        assert slip[0] == 1.0  # starts from rest: spinning in place
        assert np.all((slip[t["time_s"] > 0.1] >= 0.0) & (slip[t["time_s"] > 0.1] <= 1.0))
        rolled = np.sum(((1.0 - slip) * omega * radius)[:-1] * np.diff(t["time_s"]))
        assert rolled == pytest.approx(t["x_m"][-1] - t["x_m"][0], rel=0.01)
        sinkage = t[f"{w}_sinkage_m"]
        assert sinkage[0] == pytest.approx(s["initial_sinkage_per_wheel_m"][i], abs=1e-12)
        centre_z = t["z_m"] + COARSE.wheel_centres_m()[i] @ tilt_z
        gap = (radius - centre_z) - sinkage
        assert np.all(gap >= -1e-12) and np.all(gap < COARSE.wheel.tip_radius_m - COARSE.wheel.root_radius_m)
        assert np.median(gap) < 1e-3
        assert np.all((sinkage > 0.0) & (sinkage < radius))
    for left, right in (("fl", "fr"), ("rl", "rr")):
        for key in ("sinkage_m", "slip_ratio"):
            assert t[f"{right}_{key}"] == pytest.approx(t[f"{left}_{key}"], abs=1e-12), key
    # the rear wheels carry more of the weight and sink deeper
    assert np.mean(t["rl_sinkage_m"]) > np.mean(t["fl_sinkage_m"])


def test_wheel_states_of_mirrored_turns_are_mirrored(wheels):
    """A turn and its mirror image (see the test above it): wheel FL of one is wheel FR of the
    other, with the same sinkage and slip ratio and the opposite slip angle; turning left at
    the outer wheels' higher speed, the inner front wheel is steered less than the path turns
    and slides outward: a non-zero slip angle."""
    s = SimulationSettings(duration_s=3.0, stop_at_sector=False)
    task = ArcTask(0.6)
    a = simulate(COARSE, SAND, Command((7.0, 12.0), (6.0, 7.2, 4.8, 7.2)), task, s, wheels=wheels).trajectory
    b = simulate(COARSE, SAND, Command((-12.0, -7.0), (7.2, 6.0, 7.2, 4.8)), task, s, wheels=wheels,
                 allow_out_of_range=True).trajectory
    for w, m in (("fl", "fr"), ("fr", "fl"), ("rl", "rr"), ("rr", "rl")):
        assert b[f"{w}_sinkage_m"] == pytest.approx(a[f"{m}_sinkage_m"], abs=1e-7)
        assert b[f"{w}_slip_ratio"] == pytest.approx(a[f"{m}_slip_ratio"], abs=1e-6)
        assert b[f"{w}_slip_angle_rad"] == pytest.approx(-a[f"{m}_slip_angle_rad"], abs=1e-6)
        assert b[f"{w}_omega_rad_s"] == pytest.approx(a[f"{m}_omega_rad_s"], rel=1e-15)
    late = a["time_s"] > 1.0
    assert np.max(np.abs(a["fl_slip_angle_rad"][late])) > math.radians(0.1)


def test_evaluated_triangles_per_wheel_step_is_counted(wheels):
    """The summary's cost measure (issue 12): the mean number of triangles whose stress was
    evaluated per wheel and step, a small share of the mesh; the clipped rule evaluates only the
    triangles with a buried, leading part, fewer than the centroid rule's buried ones."""
    command = Command((0.0, 0.0), (6.0,) * 4)
    centroid = _run(wheels, command, duration=1.0, quadrature="centroid").summary
    clipped = _run(wheels, command, duration=1.0).summary
    n = centroid["evaluated_triangles_per_wheel_step"]
    assert 0.02 * centroid["triangles_per_wheel"] < n < 0.3 * centroid["triangles_per_wheel"]
    assert 0.3 * n < clipped["evaluated_triangles_per_wheel_step"] < n
    assert (centroid["quadrature"], clipped["quadrature"]) == ("centroid", "clipped")
