"""What a sweep folder shows after the runs: the selection (Algorithm 2) and its files.

    best.json       the best *sampled* run (select.best_record), also with no feasible run
    table.md        the optimum in the study's table format
    pareto.csv      the Pareto front of eps_RMS against E_dist
    scatter.png     eps_RMS vs E_dist: feasible set, threshold, optimum, Pareto front
    parameters.png  each parameter against eps_RMS and E_dist
    optimum/        the optimum simulated again with its full trajectory (summary.json,
                    trajectory.parquet, trajectory.png against the arc, forces.png)
    refined.json    with --refine: the local search's result (never in results/)

Every file is written atomically; nothing under results/ is touched.
"""

import shutil
from pathlib import Path

from .. import select as sel
from ..files import atomic_write
from .run import RunContext, SweepConfig
from .space import PARAMETERS


def write_selection(store, eps_acc_m, objective="elec", allow_incomplete=False, figures=True, optimum=True,
                    refine_budget=0, refine_starts=3):
    """Select on the finished runs and write the files above; returns (best record, refined
    report or None, the one-line message when no run is feasible, else None). ``refine_budget`` > 0 runs the local search with that many extra
    simulations from the best ``refine_starts`` feasible points."""
    config = SweepConfig.from_identity(store.identity)
    results = store.results()
    selection = sel.select(results, eps_acc_m, objective, allow_incomplete)
    record = sel.best_record(selection, config.ref_rpm, config.radius_m)
    record["finished_runs"] = len(results)
    record["design_runs"] = int(store.manifest["runs"])
    record["pruned_runs"] = int((results["status"] == "pruned").sum()) if len(results) else 0
    record["prune_eps_m"] = config.prune_eps_m or None
    store.write_json("best.json", record)
    label = f"{config.space.strategy.upper()} optimum, R = {config.radius_m:g} m"
    table = sel.study_table([{**record, "label": label}], config.ref_rpm, config.radius_m)
    atomic_write(store.dir / "table.md", lambda p: Path(p).write_text(table + "\n", encoding="utf-8"))
    front = sel.pareto_front(results, objective, allow_incomplete) if len(results) else None
    if front is not None:
        atomic_write(store.dir / "pareto.csv", lambda p: front.to_csv(p, index=False))
    if figures and len(results):
        from .. import plots

        fig = plots.sweep_scatter(results, selection, front, eps_acc_m, prune_eps_m=config.prune_eps_m or None)
        _save(fig, store.dir / "scatter.png")
        fig = plots.parameter_panels(results, objective)
        _save(fig, store.dir / "parameters.png")
    context = None
    if selection.best is None or not optimum:
        shutil.rmtree(store.dir / "optimum", ignore_errors=True)  # no stale optimum beside a new selection
    if optimum and selection.best is not None:
        context = RunContext(config)
        _write_optimum(context, selection.best, store.dir / "optimum")
    refined = None
    (store.dir / "refined.json").unlink(missing_ok=True)
    if refine_budget > 0 and selection.best is not None:
        from .refine import refine

        starts = selection.feasible.head(refine_starts).to_dict("records")
        refined = refine(config, starts, eps_acc_m, objective, refine_budget, allow_incomplete, context)
        store.write_json("refined.json", refined)
    message = sel.no_feasible_message(selection) if selection.best is None else None
    return record, refined, message


def _write_optimum(context, best, out_dir):
    from ..rover.outputs import write_run
    from ..rover.simulate import simulate

    params = [best[name] for name in PARAMETERS]
    config = context.config
    result = simulate(config.rover, config.medium, config.command(params), context.task, context.settings,
                      wheels=context.wheels, allow_out_of_range=config.space.allow_out_of_range)
    write_run(result, context.task, out_dir)


def _save(fig, path):
    import matplotlib.pyplot as plt

    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=110))
    plt.close(fig)


def summary_lines(record, refined=None):
    """Human-readable lines for a selection (stderr-free: the CLI prints them on stdout)."""
    lines = []
    runs = f"{record['finished_runs']} of {record['design_runs']} runs finished"
    if record.get("pruned_runs"):
        runs += f", {record['pruned_runs']} pruned at eps {1e3 * record['prune_eps_m']:.1f} mm"
    lines.append(f"sweep         {runs}; {record['feasible_runs']} feasible "
                 f"(eps_RMS <= {1e3 * record['eps_acc_m']:.1f} mm)")
    if record["run_id"] is not None:
        steer = "/".join(f"{a:.2f}" for a in record["steer_deg"])
        rpm = ", ".join(f"{v:.2f}" for v in record["rpm"])
        lines.append(f"optimum       run {record['run_id']}: steering {steer} deg, wheels {rpm} RPM (FL, FR, RL, RR)")
        lines.append(f"              eps_RMS {1e3 * record['eps_rms_m']:.1f} mm = {100 * record['eps_rms_rel']:.2f} % of R, "
                     f"E_dist {record['e_dist_J_per_m']:.1f} J/m ({record['objective']})")
    if refined and refined.get("refined"):
        r = refined["refined"]
        imp = refined["improvement_rel"]
        lines.append(f"refined       E_dist {r['e_dist_J_per_m']:.1f} J/m, eps_RMS {1e3 * r['eps_rms_m']:.1f} mm: "
                     f"{100 * (imp or 0.0):.2f} % below the best sample, {refined['extra_simulations']} extra simulations")
    return lines
