"""``sandsteer optimize``, ``select`` and ``compare``: Sobol sweeps of steering strategies and the
selection on them (SPEC §7).

The flags of a sweep (:func:`add_sweep_flags`) and of a selection (:func:`add_selection_flags`)
are declared once here and merged over a ``--config`` file by :mod:`sandsteer.sweep.options`;
unset flags stay None so that the file or a resumed sweep's manifest fills them.
"""

import os
import sys

from ..errors import InputError
from ..jsonout import dumps
from .flags import (add_controller_flag, add_integrator_flags, add_json_flag, add_model_flags, add_no_dynamic_flag,
                    add_plant_flags, add_ramp_flags,
                    add_rover_flag, add_wheel_flags, positive)


def add_parsers(sub):
    """The optimize, select and compare commands; returns their table entries (all draw
    figures unless --no-figures)."""
    optimize = sub.add_parser("optimize", allow_abbrev=False,
                              help="Sobol sweep of steering strategies on one arc, then selection (SPEC §7)")
    optimize.add_argument("--out", required=True, metavar="DIR", help="sweep folder (resumed when it holds this sweep)")
    add_sweep_flags(optimize)
    optimize.add_argument("--fresh", action="store_true", help="remove what a sweep wrote in DIR and start over")
    add_selection_flags(optimize)

    select = sub.add_parser("select", allow_abbrev=False,
                            help="select again on a sweep folder (no sweep runs; the optimum is simulated again "
                                 "only when another run is chosen)")
    select.add_argument("dir", metavar="DIR", help="sweep folder written by optimize")
    add_selection_flags(select)

    compare = sub.add_parser("compare", allow_abbrev=False,
                             help="front steering against differential steering, optimised per radius")
    compare.add_argument("--radii", nargs="+", type=positive, metavar="R", help="arc radii [m] (default 0.45 0.6 0.9)")
    compare.add_argument("--out", required=True, metavar="DIR", help="study folder: one sweep folder per radius and strategy")
    add_sweep_flags(compare, radius=False, strategy=False)
    add_selection_flags(compare)
    robustness = sub.add_parser("robustness", allow_abbrev=False,
                                help="each sweep's optimum driven on sand scaled from the model's: tracking and energy "
                                     "against the plant scale, open loop beside closed loop (issue 16)")
    robustness.add_argument("dirs", nargs="+", metavar="SWEEP_DIR", help="sweep folders with a selected optimum")
    add_plant_flags(robustness, scales=True)
    robustness.add_argument("--out", required=True, metavar="DIR",
                            help="write robustness.csv, robustness.md and robustness.png here")
    add_json_flag(robustness, "print the rows and savings as JSON only")
    return {"optimize": cmd_optimize, "select": cmd_select,
            "compare": cmd_compare, "robustness": cmd_robustness}


def add_sweep_flags(p, radius=True, strategy=True):
    """What decides a sweep's numbers (sweep.options.KEYS), every flag unset unless given."""
    p.add_argument("--config", metavar="FILE.toml", help="any of these options as TOML keys (flags override it)")
    if radius:
        p.add_argument("--radius", type=positive, help="arc radius [m] (required for a new sweep)")
    if strategy:
        p.add_argument("--strategy", choices=("fs", "ds"), help="fs: all five free (default); ds: no steering")
    p.add_argument("--samples", type=int, help="Sobol points (default 8000)")
    p.add_argument("--seed", type=int, help="Sobol scrambling seed (default 0)")
    p.add_argument("--range", nargs=3, action="append", metavar=("NAME", "LO", "HI"),
                   help="range of a parameter (steer_fl_deg, steer_fr_deg, ratio_fr, ratio_rl, ratio_rr) or, with "
                        "--controller arc, of a [controller] gain swept with them (gain_k_heading, gain_k_cross_per_s, "
                        "gain_soft_speed_m_s, gain_k_yaw_per_s, gain_speed_authority, gain_steer_rate_deg_per_s), "
                        "repeatable")
    p.add_argument("--prune", action="store_true", default=None,
                   help="stop runs whose eps_RMS provably exceeds eps_acc (recorded as pruned)")
    p.add_argument("--workers", type=int, help="processes (default: every core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster of this scheduler (tcp://host:8786)")
    p.add_argument("--cluster", choices=("local",),
                   help="local: start a Dask LocalCluster of --workers processes on this machine")
    add_rover_flag(p)
    add_wheel_flags(p, default=None, help="replace the rover's wheels", file_defaults=False)
    add_model_flags(p, defaults=False)
    add_ramp_flags(p, defaults=False)
    p.add_argument("--duration", type=positive, help="T_max [s] (default twice the no-slip arc time)")
    p.add_argument("--ref-rpm", type=positive, help="FL wheel speed the ratios multiply (default 6)")
    add_no_dynamic_flag(p, defaults=False)
    add_integrator_flags(p)
    add_controller_flag(p, defaults=False)
    p.add_argument("--allow-out-of-range", action="store_true", default=None, help="permit steering ranges beyond 0-15 deg")


def add_selection_flags(p):
    """How the optimum is chosen from a sweep (SPEC §7), every flag unset unless given."""
    p.add_argument("--eps-acc", type=positive, metavar="M", help="accuracy threshold eps_acc [m]")
    p.add_argument("--eps-acc-rel", type=positive, metavar="FRACTION",
                   help="accuracy threshold as a fraction of R (default 0.05)")
    p.add_argument("--objective", choices=("elec", "mech"), help="energy per metre to minimise (default elec)")
    p.add_argument("--allow-incomplete", action="store_true", default=None, help="also select runs that did not finish the arc")
    p.add_argument("--refine", action="store_true", default=None, help="local search (COBYLA) from the best feasible runs")
    p.add_argument("--refine-budget", type=int, metavar="N", help="extra simulations for --refine (default 200)")
    p.add_argument("--no-figures", action="store_true", default=None, help="skip the figures (and remove those an earlier selection drew)")
    add_json_flag(p, "print best.json (compare: the comparison) only")


EXIT_NO_FEASIBLE = 3


def _selection_options(opts):
    """The SelectionChoice of the merged options, made (and so checked) before any run."""
    from ..optimize.outputs import SelectionChoice

    return SelectionChoice(**{key: opts[key] for key in ("objective", "allow_incomplete", "figures", "refine",
                                                         "refine_budget") if key in opts})


def _report_selection(store, eps, choice, as_json, runs=None):
    from ..optimize.outputs import previous_selection, summary_lines, write_selection

    record, refined, message = write_selection(store, eps, runs=runs, **choice.keywords())
    if as_json:
        print(dumps(record))
    else:
        print("\n".join(summary_lines(record, refined)))
        if record["run_id"] is None and previous_selection(store.dir) is not None:
            print(f"written       nothing: {store.dir}/ keeps its previous selection")
        else:
            print(f"written       {store.dir}/ (best.json, table.md, pareto.csv"
                  + (", scatter.png, parameters.png" if choice.figures else "")
                  + (", optimum/" if record["run_id"] is not None else "")
                  + (", refined.json" if refined else "") + ")")
    if message:
        print(f"sandsteer: {message}", file=sys.stderr)
        return EXIT_NO_FEASIBLE
    return 0


def _executor(opts):
    """The executor the options name (this machine's cores, or a Dask cluster), a context
    manager. With Dask, the client's own log (reconnect attempts, cancelled keys) would bury the
    one line sandsteer prints: the executor quietens it while it is open."""
    from ..sweep.executors import open_executor

    return open_executor(opts.get("workers"), opts.get("scheduler"), opts.get("cluster"), quiet_logs=True)


def cmd_optimize(args):
    from ..sweep import options as so
    from ..sweep.config import SweepConfig
    from ..sweep.run import run_sweep
    from ..sweep.store import read_manifest, sweep_folder

    opts = so.options_from(args)
    manifest = None if args.fresh else read_manifest(args.out) if os.path.isdir(args.out) else None
    base = SweepConfig.from_manifest(manifest) if manifest else None
    config = so.sweep_config(opts, base)
    eps = so.selection_eps_m(opts, config)
    choice = _selection_options(opts)
    with sweep_folder(args.out, args.fresh):  # held by this process (the client) to the end
        with _executor(opts) as executor:
            store = run_sweep(config, args.out, fresh=args.fresh, executor=executor)
        if config.samples < 8000 and base is None:
            print(f"sandsteer: {config.samples} Sobol samples (the study used 8,000)", file=sys.stderr)
        _say_how_many(store, config, base)
        _warn_if_pruned_tighter(config, eps)
        return _report_selection(store, eps, choice, args.json, config.samples)


def _say_how_many(store, config, base, where="sandsteer"):
    """One stderr line where the runs asked for are not the whole design the folder had."""
    from ..optimize.outputs import runs_note

    note = runs_note(store, config, base)
    if note:
        print(f"{where}: {note}", file=sys.stderr)


def cmd_select(args):
    from ..sweep import options as so
    from ..sweep.config import SweepConfig
    from ..sweep.store import SweepStore, folder_lock

    opts = so.options_from(args)
    store = SweepStore.open(args.dir)
    with folder_lock(args.dir):
        if not store.parts():
            raise InputError(f"{args.dir}: no run has finished yet (0 of {store.manifest['runs']}); "
                             f"sandsteer optimize --out {args.dir} resumes the sweep")
        config = SweepConfig.from_manifest(store.manifest)
        eps = so.selection_eps_m(opts, config)
        _warn_if_pruned_tighter(config, eps)
        return _report_selection(store, eps, _selection_options(opts), args.json)


def _warn_if_pruned_tighter(config, eps):
    if config.prune_eps_m and eps > config.prune_eps_m * (1 + 1e-12):
        print(f"sandsteer: warning: runs were pruned at eps_acc {1e3 * config.prune_eps_m:.1f} mm; at "
              f"{1e3 * eps:.1f} mm some pruned runs might have been feasible", file=sys.stderr)


def cmd_compare(args):
    from ..optimize.compare import DEFAULT_RADII_M, compare_strategies, plan_comparison
    from ..sweep import options as so
    from ..sweep.executors import check_workers

    opts = so.options_from(args)
    radii = args.radii or opts.get("radii") or list(DEFAULT_RADII_M)
    choice = _selection_options(opts)
    check_workers(opts.get("workers"))  # a bad count is refused before any folder is read
    sweeps = plan_comparison(args.out, radii, opts)  # every configuration checked before any run starts
    executor_options = {"workers": opts.get("workers"), "scheduler": opts.get("scheduler"),
                        "cluster": opts.get("cluster"), "quiet_logs": True}
    comparison = compare_strategies(sweeps, args.out, executor_options=executor_options, **choice.keywords())
    if args.json:
        print(dumps({"rows": comparison.rows, "objective": comparison.objective}))
    else:
        print(comparison.markdown)
        print(f"written       {comparison.out_dir}/ ({', '.join(comparison.files)}, one sweep folder per radius "
              "and strategy)")
    if not comparison.any_feasible:
        print("sandsteer: no feasible run for any strategy at any radius: nothing to compare", file=sys.stderr)
        return EXIT_NO_FEASIBLE
    return 0


def cmd_robustness(args):
    from ..optimize.robustness import check_scales, run_robustness

    scales = check_scales(args.plant_scale)
    plant = None
    if args.plant_medium is not None:
        from ..terrain.media import load_medium

        plant = load_medium(args.plant_medium)
    rows, savings, paths = run_robustness(args.dirs, scales, args.out, plant,
                                          say=lambda line: print(f"sandsteer: {line}", file=sys.stderr))
    if args.json:
        print(dumps({"rows": rows, "fs_over_ds_savings": savings}))
    else:
        print(paths[1].read_text(encoding="utf-8"), end="")
        print(f"written       {args.out}/ (robustness.csv, robustness.md, robustness.png)")
    # the table is written either way; with no optimum anywhere there was nothing to drive
    return EXIT_NO_FEASIBLE if all(r["run_id"] is None for r in rows) else 0
