"""``sandsteer simulate``: the rover driving one steering command on the reference arc (SPEC §5-§7).

The flags alone decide the command (a group G1..G6, --steer-deg with --rpm or --ratios), the
rover (--rover, --wheel) and the medium; the records check their values (Command.check,
SimulationSettings, ArcTask, and equilibrium_from_sinkage the --initial-sinkage-mm) before the
output folder is created and the simulator runs.
"""

import dataclasses
import math
import sys
import time
from pathlib import Path

from ..errors import InputError
from ..jsonout import dumps
from ..units import MM_PER_M, mm_to_m
from .flags import (add_controller_flag, add_integrator_flags, add_json_flag, add_model_flags, add_no_dynamic_flag,
                    add_plant_flags, add_ramp_flags, add_rover_flag, add_wheel_flags, finite, integration_from,
                    non_negative, positive, said_as_flags)
from .wheel import WHEEL_TYPE_NAMES, generator

#: The measured sinkages of rover.simulate.equilibrium_from_sinkage (fields FL..RR) as
#: --initial-sinkage-mm gives them.
SINKAGE_FLAGS = {wheel: (f"--initial-sinkage-mm {wheel}", MM_PER_M, "mm") for wheel in ("FL", "FR", "RL", "RR")}


def add_parsers(sub):
    """The simulate command; returns its table entry (it draws with --out)."""
    simulate = sub.add_parser("simulate", allow_abbrev=False,
                              help="simulate the rover driving a steering command on the reference arc")
    simulate.add_argument("--group", help="one of the study's configurations G1..G6 (SPEC §7)")
    simulate.add_argument("--radius", type=positive, help="arc radius [m] (default 0.6, or the group's)")
    simulate.add_argument("--steer-deg", nargs=2, type=finite, metavar=("FL", "FR"), help="steering angles [deg]")
    simulate.add_argument("--rpm", nargs=4, type=finite, metavar=("FL", "FR", "RL", "RR"), help="wheel speeds [RPM]")
    simulate.add_argument("--ratios", nargs=3, type=finite, metavar=("FR", "RL", "RR"),
                          help="speed ratios to the FL wheel at --ref-rpm")
    simulate.add_argument("--ref-rpm", type=finite, default=6.0, help="FL wheel speed with --ratios (default 6)")
    add_rover_flag(simulate)
    add_wheel_flags(simulate, default=None,
                    help="replace the rover's wheels: a built-in wheel or a mesh file (left-hand wheel)")
    simulate.add_argument("--print-rover", action="store_true", help="print the resolved rover TOML and exit")
    add_model_flags(simulate)
    add_ramp_flags(simulate)
    simulate.add_argument("--initial-sinkage-mm", nargs=4, type=non_negative, metavar=("FL", "FR", "RL", "RR"),
                          help="measured static sinkage of each wheel, instead of solving the equilibrium")
    simulate.add_argument("--duration", type=positive, help="T_max [s] (default twice the no-slip arc time)")
    simulate.add_argument("--no-stop-at-sector", action="store_true", help="run the whole duration")
    simulate.add_argument("--no-rest-hold", action="store_true",
                          help="no rest hold: a parked rover (every wheel still) feels the raw RFT rest forces")
    add_integrator_flags(simulate)
    simulate.add_argument("--sample-hz", type=positive, default=100.0, help="trajectory sampling (default 100)")
    add_no_dynamic_flag(simulate)
    add_controller_flag(simulate)
    add_plant_flags(simulate)
    simulate.add_argument("--allow-out-of-range", action="store_true", help="permit steering outside 0-15 deg")
    simulate.add_argument("--out", metavar="DIR", help="write trajectory.parquet, summary.json, forces.png, trajectory.png")
    add_json_flag(simulate, "print the summary as JSON only")
    return {"simulate": cmd_simulate}


def cmd_simulate(args):
    from ..rover.groups import GROUPS

    # what the flags alone decide is refused before the simulator (Numba, SciPy) is imported
    if args.group is not None:
        if args.group.upper() not in GROUPS:
            raise InputError(f"unknown group {args.group!r} (choose from {', '.join(GROUPS)})")
        if args.steer_deg or args.rpm or args.ratios:
            raise InputError("--group sets steering and speeds: leave out --steer-deg, --rpm and --ratios")
    elif args.rpm and args.ratios:
        raise InputError("give wheel speeds as --rpm or as --ratios, not both")
    from ..rover.spec import RoverSpec, load_rover

    rover = load_rover(args.rover) if args.rover else RoverSpec()
    if args.wheel is not None:
        from ..geometry.io import FileWheel

        wheel = generator(args.wheel) if args.wheel in WHEEL_TYPE_NAMES else FileWheel(
            args.wheel, args.mesh_units, args.axle, tuple(args.centre_mm) if args.centre_mm else None)
        wheel.mesh()  # a bad file is refused here, before anything runs
        rover = dataclasses.replace(rover, wheel=wheel)
    if args.print_rover:
        print("# keys a rover file leaves out come from the default rover (sandsteer simulate --print-rover)")
        print(rover.to_toml(), end="")
        return 0
    from ..rover.simulate import Command, SimulationSettings, plant_medium, simulate
    from ..task import ArcTask
    from ..terrain.media import load_medium

    medium = load_medium(args.medium)
    plant = load_medium(args.plant_medium) if args.plant_medium else None
    if args.leading_ramp_deg is not None:
        medium = medium.with_overrides(leading_ramp_deg=args.leading_ramp_deg)
        plant = plant.with_overrides(leading_ramp_deg=args.leading_ramp_deg) if plant is not None else None
    model_medium = medium
    # the rover drives on the plant's sand; nothing of the run reads the model's (the strategy
    # was chosen on it, the controller reads no sand)
    medium = plant_medium(medium, args.model, args.plant_scale, plant)
    if args.group is not None:
        radius, steer, rpm = GROUPS[args.group.upper()]
        command = Command(steer, rpm)
        radius = args.radius or radius
    else:
        steer = tuple(args.steer_deg) if args.steer_deg else (0.0, 0.0)
        if args.ratios:
            command = Command.from_ratios(steer, args.ratios, args.ref_rpm)
        else:
            command = Command(steer, tuple(args.rpm) if args.rpm else (args.ref_rpm,) * 4)
        radius = args.radius or 0.6
    integration = integration_from(args)
    settings = SimulationSettings(
        dt_s=integration.dt_s, duration_s=args.duration, stop_at_sector=not args.no_stop_at_sector,
        contact_filter_s=integration.contact_filter_s,
        rest_hold_m_s=0.0 if args.no_rest_hold else SimulationSettings.rest_hold_m_s,
        sample_hz=args.sample_hz, model=args.model, dynamic=not args.no_dynamic, quadrature=args.quadrature,
        integrator=integration.integrator, jacobian_every=integration.jacobian_every,
        jacobian_mesh=integration.jacobian_mesh, controller=args.controller)
    task = ArcTask(radius)
    # everything that can be refused is checked before the output folder is created
    command.check(rover, args.allow_out_of_range)
    if settings.controller != "none":
        rover.controller.period_steps(settings.dt_s)
    if settings.duration_s is None:
        from ..rover.simulate import default_duration_s

        default_duration_s(task, command, rover.wheel_radius_m)
    if args.out:
        from ..rover.outputs import check_run_out_dir

        check_run_out_dir(args.out)  # created only when its files are written
    wheels = equilibrium = None
    if args.initial_sinkage_mm:
        from ..rover.simulate import equilibrium_from_sinkage, prepare_wheels

        wheels = prepare_wheels(rover)
        with said_as_flags(SINKAGE_FLAGS):
            equilibrium = equilibrium_from_sinkage(rover, wheels, medium,
                                                   [mm_to_m(v) for v in args.initial_sinkage_mm], settings.model,
                                                   tuple(math.radians(a) for a in command.steer_deg),
                                                   settings.quadrature)
    result = simulate(rover, medium, command, task, settings, wheels=wheels, equilibrium=equilibrium,
                      allow_out_of_range=args.allow_out_of_range, progress=_RunProgress())
    from ..rover.outputs import provenance

    recorded = provenance(rover, medium, settings.model, settings.controller)  # in summary.json and --json alike
    recorded.update(plant_scale=args.plant_scale, model_medium=model_medium.name)
    if args.out:
        from ..rover.outputs import write_run

        write_run(result, task, args.out, recorded)
    s = {**result.summary, **recorded}
    if args.json:
        print(dumps(s))
        return 0

    def num(value, scale=1.0, fmt=".1f"):
        return "n/a" if value is None else format(value * scale, fmt)

    print(f"status        {s['status']}")
    print(f"command       steering {s['steer_deg'][0]:g}/{s['steer_deg'][1]:g} deg, wheels "
          + "/".join(f"{r:g}" for r in s['wheel_rpm']) + " RPM, arc R = " + f"{radius:g} m")
    print(f"run           {s['sim_time_s']:.2f} s simulated in {s['steps']} steps of {s['dt_s'] * 1e3:g} ms, "
          f"completed {'yes' if s['completed'] else 'no'} (swept {s['swept_angle_deg']:.1f} deg), "
          f"initial sinkage {s['initial_sinkage_m'] * 1e3:.2f} mm")
    print(f"tracking      eps_RMS {num(s['eps_rms_m'], 1e3)} mm = {num(s['eps_rms_rel'], 100, '.2f')} % of R, "
          f"path {s['distance_m']:.3f} m")
    print(f"energy        {num(s['e_dist_elec_J_per_m'])} J/m electrical, "
          f"{num(s['e_dist_mech_J_per_m'], 1.0, '.2f')} J/m mechanical")
    if settings.controller != "none" or args.plant_scale != 1.0 or plant is not None:
        print(f"control       {settings.controller}, plant {medium.name} at {args.plant_scale:g} x the scale "
              f"of the model's {model_medium.name}, steering servos {s['energy_servo_elec_J']:.3g} J electrical")
    print(f"speed         {s['wall_time_s']:.2f} s wall ({1e6 * s['wall_time_s'] / max(1, s['steps']):.0f} us/step), "
          f"compile {s['compile_time_s']:.1f} s, whole command {time.perf_counter() - args.started_s:.1f} s")
    print(f"triangles     {s['evaluated_triangles_per_wheel_step']:.0f} of {s['triangles_per_wheel']} evaluated "
          f"per wheel and step ({s['quadrature']} rule)")
    if args.out:
        print(f"written       {Path(args.out)}/ (trajectory.parquet, summary.json, forces.png, trajectory.png)")
    return 0


#: A simulation that has run this long [s] shows a progress line on a terminal.
PROGRESS_AFTER_S = 3.0


class _RunProgress:
    """simulate's progress callback: one updating line on stderr when it is a terminal, once the
    run has taken PROGRESS_AFTER_S, ended by a newline when the run is over."""

    def __init__(self):
        self.stream = sys.stderr
        self.start = time.perf_counter()
        self.shown = False

    def __call__(self, sim_time_s, duration_s, done):
        elapsed = time.perf_counter() - self.start
        if not self.stream.isatty() or not (self.shown or (not done and elapsed >= PROGRESS_AFTER_S)):
            return
        self.shown = True
        self.stream.write(f"\rsimulate: {sim_time_s:6.1f} of {duration_s:g} s simulated "
                          f"({100 * sim_time_s / duration_s:3.0f} %), {elapsed:4.0f} s wall" + ("\n" if done else ""))
        self.stream.flush()
