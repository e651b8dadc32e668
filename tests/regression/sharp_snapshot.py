"""Writes groups_sharp_5s.json: G3 and G6 on the default rover, stopped at T_max = 5 s, as the
code of commit 050d39d (before the leading ramp of SPEC §4 step 3 existed) makes them. It is run
with that commit's code, never with the code under test:

    git worktree add /tmp/sandsteer-050d39d 050d39d
    python3.11 -m venv /tmp/sandsteer-050d39d/.venv
    /tmp/sandsteer-050d39d/.venv/bin/pip install -e /tmp/sandsteer-050d39d
    /tmp/sandsteer-050d39d/.venv/bin/python tests/regression/sharp_snapshot.py --check-default

--check-default first runs both groups at the default T_max and stops unless they equal
groups_sharp.json bit for bit (the snapshot of that commit's full runs), which shows that the
interpreter runs the code that made groups_sharp.json; then it writes groups_sharp_5s.json.
Only the API that 050d39d and later commits share is used."""

import json
import sys
from pathlib import Path

from sandsteer.rover.simulate import GROUPS, Command, SimulationSettings, prepare_wheels, simulate
from sandsteer.rover.spec import RoverSpec
from sandsteer.task import ArcTask
from sandsteer.terrain.media import PRESETS

HERE = Path(__file__).parent
KEYS = ("eps_rms_m", "eps_rms_rel", "distance_m", "e_dist_mech_J_per_m", "e_dist_elec_J_per_m", "sim_time_s",
        "steps", "initial_sinkage_m")
SHORT_T_MAX_S = 5.0


def runs(duration_s):
    rover = RoverSpec()
    wheels = prepare_wheels(rover)
    data = {}
    for group in ("G3", "G6"):
        radius, steer, rpm = GROUPS[group]
        summary = simulate(rover, PRESETS["quartz_sand"], Command(steer, rpm), ArcTask(radius),
                           SimulationSettings(duration_s=duration_s), wheels=wheels).summary
        data[group] = {key: summary[key] for key in KEYS + ("status", "completed")}
        print(duration_s, group, data[group], file=sys.stderr, flush=True)
    return data


if __name__ == "__main__":
    if "--check-default" in sys.argv:
        if runs(None) != json.loads((HERE / "groups_sharp.json").read_text()):
            sys.exit("the default-T_max runs differ from groups_sharp.json: not the code of 050d39d")
    (HERE / "groups_sharp_5s.json").write_text(json.dumps(runs(SHORT_T_MAX_S), indent=2) + "\n")
