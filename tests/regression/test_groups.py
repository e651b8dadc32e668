"""The study's configurations G1-G6 on the default rover (SPEC §7): each runs with status ok,
completes the sector within the default T_max, and reproduces its snapshot.

The settings were optimised on the study's own robot; with sandsteer's estimated geometry they
need not track the arcs closely, and nothing is tuned to make them. Regenerate the snapshot
after an intended change of the physics with

    python -m tests.regression.test_groups --regenerate

groups_sharp.json holds G3 and G6 as the code made them just before the leading ramp (SPEC §4
step 3) existed (commit 050d39d; groups.json of that time was older still, 1e-16 off in the last
digits, hidden by the rel=1e-6 check); groups_sharp_5s.json holds the same two runs stopped at
T_max = 5 s (2,500 steps), made by tests/regression/sharp_snapshot.py with the code of 050d39d
itself, after that code had reproduced groups_sharp.json bit for bit. The sharp rule
(leading_ramp_deg = 0) must still reproduce the 5 s runs: bit for bit until the wheel-force
kernel took fused multiply-adds and per-position sums (issue 12 part 4), since then to 1e-12
relative (that change moved the 5 s metrics by at most 1.9e-14 relative, G6's eps_rms; step
counts, status and completion stay exact). The sharp rule decides
at every buried triangle of every step, and a bit that differs in any step shows in the state
of every later one, so 2,500 steps of each group (past the start of the chatter detector at
2 s, with the rover turning on its arc) hold the sharp rule to the code of 050d39d at about a
ninth of the full runs' 43,786 steps. What only the end of a run reaches (the sector's
completion) is tested above, with the ramp. Neither file is regenerated from the code under
test.
"""

import dataclasses

import json
import sys
from pathlib import Path

import pytest

from sandsteer.geometry.wheels import SpiralWheel
from sandsteer.integration import DEFAULT_INTEGRATION, STUDY_INTEGRATION
from sandsteer.rover.simulate import GROUPS, Command, SimulationSettings, prepare_wheels, simulate
from sandsteer.rover.spec import RoverSpec
from sandsteer.task import ArcTask
from sandsteer.terrain.media import PRESETS

SNAPSHOT = Path(__file__).with_name("groups.json")
SHARP_SNAPSHOT = Path(__file__).with_name("groups_sharp.json")
SHARP_SNAPSHOT_5S = Path(__file__).with_name("groups_sharp_5s.json")
KEYS = ("eps_rms_m", "eps_rms_rel", "distance_m", "e_dist_mech_J_per_m", "e_dist_elec_J_per_m", "sim_time_s",
        "steps", "initial_sinkage_m")
ROVER = RoverSpec()
#: The rover of 050d39d, whose runs the sharp snapshots hold: the spiral wheel and quadrature
#: that were the defaults until issue 12 part 3 (23,240 triangles, the centroid rule).
SHARP_ROVER = RoverSpec(wheel=SpiralWheel(segment_mm=1.25, slices=20, side_factor=3.0, steep_factor=0.5))
SHARP_QUADRATURE = "centroid"


def run_group(group, wheels, medium=PRESETS["quartz_sand"], duration_s=None, integration=DEFAULT_INTEGRATION,
              rover=ROVER, quadrature=None):
    radius, steer, rpm = GROUPS[group]
    settings = SimulationSettings(duration_s=duration_s, dt_s=integration.dt_s,
                                  contact_filter_s=integration.contact_filter_s, integrator=integration.integrator,
                                  jacobian_every=integration.jacobian_every,
                                  jacobian_mesh=integration.jacobian_mesh,
                                  **({"quadrature": quadrature} if quadrature else {}))
    return simulate(rover, medium, Command(steer, rpm), ArcTask(radius), settings, wheels=wheels).summary


@pytest.fixture(scope="module")
def wheels():
    return prepare_wheels(ROVER)


@pytest.fixture(scope="module")
def sharp_wheels():
    return prepare_wheels(SHARP_ROVER)


@pytest.fixture(scope="module")
def snapshot():
    return json.loads(SNAPSHOT.read_text())


@pytest.mark.parametrize("group", sorted(GROUPS))
def test_group_runs_completes_and_matches_snapshot(group, wheels, snapshot):
    summary = run_group(group, wheels)
    assert summary["status"] == "ok"
    assert summary["completed"] and summary["sim_time_s"] < summary["duration_s"]
    for key in KEYS:
        assert summary[key] == pytest.approx(snapshot[group][key], rel=1e-6), key
    if group == "G3":
        # SPEC §6: the motor defaults are calibrated so that G3 lands within 10 % of the
        # study's measured 184 J/m; mechanical work is a few per cent of it
        assert summary["e_dist_elec_J_per_m"] == pytest.approx(184.0, rel=0.10)
        assert summary["e_dist_mech_J_per_m"] < 0.1 * summary["e_dist_elec_J_per_m"]


@pytest.mark.parametrize("group", ["G3", "G6"])
def test_sharp_rule_reproduces_the_snapshot_before_the_ramp(group, sharp_wheels):
    before = json.loads(SHARP_SNAPSHOT_5S.read_text())[group]
    # the 5 s snapshot starts from the full runs' static pose (one code made both files)
    assert before["initial_sinkage_m"] == json.loads(SHARP_SNAPSHOT.read_text())[group]["initial_sinkage_m"]
    # ... and with the integration, wheel and quadrature of that time
    summary = run_group(group, sharp_wheels, dataclasses.replace(PRESETS["quartz_sand"], leading_ramp_deg=0.0),
                        duration_s=before["sim_time_s"], integration=STUDY_INTEGRATION, rover=SHARP_ROVER,
                        quadrature=SHARP_QUADRATURE)
    assert before["steps"] == 2500 and not before["completed"]
    for key in KEYS + ("status", "completed"):
        if isinstance(before[key], float):
            assert summary[key] == pytest.approx(before[key], rel=1e-12, abs=0.0), key
        else:
            assert summary[key] == before[key], key


def regenerate():
    wheels = prepare_wheels(ROVER)
    data = {}
    for group in sorted(GROUPS):
        summary = run_group(group, wheels)
        data[group] = {key: summary[key] for key in KEYS + ("status", "completed")}
        print(group, data[group], flush=True)
    SNAPSHOT.write_text(json.dumps(data, indent=2) + "\n")


if __name__ == "__main__":
    if "--regenerate" in sys.argv:
        regenerate()
