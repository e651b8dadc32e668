"""What a sweep folder shows after the runs: the selection (Algorithm 2) and its files.

    best.json       the best *sampled* run (select.best_record), also with no feasible run
    table.md        the optimum in the study's table format
    pareto.csv      the Pareto front of eps_RMS against E_dist
    scatter.png     eps_RMS vs E_dist: feasible set, threshold, optimum, Pareto front
    parameters.png  each parameter against eps_RMS and E_dist
    optimum/        the optimum simulated again with its full trajectory (summary.json,
                    trajectory.parquet, trajectory.png against the arc, forces.png) and
                    source.json: the run_id, sweep hash and code version it was made from
    refined.json    with --refine: the local search's result (never in results/)

Every file is written atomically, under the folder's lock; nothing under results/ is touched.
A selection with no feasible run leaves a previous selection that had one as it was (a
threshold tried costs nothing); an optimum/ made from the same run of the same sweep by the same
code is kept, not simulated again.
"""

import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from .. import __version__
from ..errors import InputError
from ..files import atomic_write
from ..sweep.config import SweepConfig
from ..sweep.context import RunContext
from ..sweep.store import OPTIMUM, OPTIMUM_FILES, STAGING, folder_lock, remove_optimum
from ..validate import is_count
from . import select as sel
from .pareto import pareto_front


@dataclass(frozen=True)
class SelectionChoice:
    """How the optimum of a sweep is chosen and written (SPEC §7), checked when it is made, so
    that a bad choice is refused before any run: ``objective`` one of :data:`select.OBJECTIVES`
    (the energy per metre minimised); ``allow_incomplete`` also selects runs that did not finish
    the arc; ``figures`` draws scatter.png and parameters.png; ``refine`` runs the local search
    (:mod:`.refine`) with ``refine_budget`` (a whole number > 0) extra simulations."""

    objective: str = "elec"
    allow_incomplete: bool = False
    figures: bool = True
    refine: bool = False
    refine_budget: int = 200

    def __post_init__(self):
        sel.objective_column(self.objective)
        if not is_count(self.refine_budget) or self.refine_budget <= 0:
            raise InputError(f"refine_budget (--refine-budget) must be a positive whole number, "
                             f"got {self.refine_budget!r}")
        for name in ("allow_incomplete", "figures", "refine"):
            object.__setattr__(self, name, bool(getattr(self, name)))
        object.__setattr__(self, "refine_budget", int(self.refine_budget))

    def keywords(self):
        """The choice as the keywords of :func:`write_selection` and
        :func:`sandsteer.optimize.compare.compare_strategies` (refine_budget 0 without ``refine``)."""
        return {"objective": self.objective, "allow_incomplete": self.allow_incomplete, "figures": self.figures,
                "refine_budget": self.refine_budget if self.refine else 0}


#: The figures of a selection, drawn into the sweep folder unless ``figures`` is False.
SWEEP_FIGURES = ("scatter.png", "parameters.png")


def write_selection(store, eps_acc_m, objective="elec", allow_incomplete=False, figures=True, optimum=True,
                    refine_budget=0, refine_starts=3, runs=None):
    """Select on the finished runs and write the files above; returns (best record, refined
    report or None, the one-line message when no run is feasible, else None). With no feasible
    run and a previous selection that had one, nothing is written and the message says the
    previous one is kept. ``refine_budget`` > 0 runs the local search with that many extra
    simulations from the best ``refine_starts`` feasible points. ``runs``: select over the
    first that many runs of the design only (None: all of them)."""
    with folder_lock(store.dir):
        return _write_selection(store, eps_acc_m, objective, allow_incomplete, figures, optimum, refine_budget,
                                refine_starts, runs)


def _write_selection(store, eps_acc_m, objective, allow_incomplete, figures, optimum, refine_budget,
                     refine_starts, runs):
    config = SweepConfig.from_manifest(store.manifest)
    stored_runs = int(store.manifest["runs"])
    runs = stored_runs if runs is None else min(int(runs), stored_runs)
    results = store.results()
    if len(results) and runs < stored_runs:  # a smaller N: the first N runs of the same design
        results = results[results["run_id"] < runs].reset_index(drop=True)
    selection = sel.select(results, eps_acc_m, objective, allow_incomplete)
    record = sel.best_record(selection, config.ref_rpm, config.radius_m)
    record["finished_runs"] = len(results)
    record["design_runs"] = runs
    record["stored_design_runs"] = stored_runs
    record["pruned_runs"] = int((results["status"] == "pruned").sum()) if len(results) else 0
    record["prune_eps_m"] = config.prune_eps_m or None
    if selection.best is None:
        message = sel.no_feasible_message(selection)
        previous = previous_selection(store.dir)
        if previous is not None:
            return record, None, (f"{message}; kept the previous selection (run {previous['run_id']} at eps_acc "
                                  f"{1e3 * previous['eps_acc_m']:.1f} mm) in {store.dir}")
    context = None
    staged = None
    try:
        if optimum and selection.best is not None and not _optimum_is_of(store, selection.best["run_id"]):
            # simulated before any file changes: an interrupted simulation leaves the old selection whole
            context = RunContext(config)
            staged = store.dir / STAGING
            shutil.rmtree(staged, ignore_errors=True)
            _write_optimum(context, selection.best, staged)
            _write_source(store, selection.best["run_id"], staged)
        label = f"{config.space.strategy.upper()} optimum, R = {config.radius_m:g} m"
        table = sel.study_table([{**record, "label": label}], config.ref_rpm, config.radius_m)
        if record.get("gains"):
            table += f"\nswept [controller] gains of the optimum: {sel.gains_text(record['gains'])}\n"
        atomic_write(store.dir / "table.md", lambda p: Path(p).write_text(table + "\n", encoding="utf-8"))
        front = pareto_front(results, objective, allow_incomplete) if len(results) else None
        if front is not None:
            atomic_write(store.dir / "pareto.csv", lambda p: front.to_csv(p, index=False))
        if figures and len(results):
            from .figures import parameter_panels, sweep_scatter

            fig = sweep_scatter(results, selection, front, eps_acc_m, prune_eps_m=config.prune_eps_m or None)
            save_figure(fig, store.dir / "scatter.png")
            save_figure(parameter_panels(results, objective), store.dir / "parameters.png")
        else:  # no stale figures of an earlier selection beside the new one
            for name in SWEEP_FIGURES:
                (store.dir / name).unlink(missing_ok=True)
        if selection.best is None or not optimum:
            remove_optimum(store.dir)  # no stale optimum beside a new selection
        elif staged is not None:
            _replace_optimum(staged, store.dir / OPTIMUM)
        store.write_json("best.json", record)
    finally:
        if staged is not None:  # a write that failed after the staging leaves no staging folder
            shutil.rmtree(staged, ignore_errors=True)
    refined = None
    (store.dir / "refined.json").unlink(missing_ok=True)
    if refine_budget > 0 and selection.best is not None:
        from .refine import refine

        starts = selection.feasible.head(refine_starts).to_dict("records")
        refined = refine(config, starts, eps_acc_m, objective, refine_budget, allow_incomplete, context)
        store.write_json("refined.json", refined)
    message = sel.no_feasible_message(selection) if selection.best is None else None
    return record, refined, message


def previous_selection(out_dir):
    """best.json of ``out_dir`` where it names an optimum, else None."""
    try:
        record = json.loads((Path(out_dir) / "best.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if isinstance(record, dict) and record.get("run_id") is not None and record.get("eps_acc_m") is not None:
        return record
    return None


def _source(store, run_id):
    return {"run_id": int(run_id), "config_hash": store.manifest["config_hash"], "code_version": __version__}


def _optimum_is_of(store, run_id):
    """True when optimum/ holds every file of a simulation of ``run_id`` of this sweep by this
    code version (its source.json says so)."""
    folder = store.dir / OPTIMUM
    try:
        made = json.loads((folder / "source.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return made == _source(store, run_id) and all((folder / name).is_file() for name in OPTIMUM_FILES)


def _write_source(store, run_id, folder):
    text = json.dumps(_source(store, run_id), indent=2) + "\n"
    atomic_write(Path(folder) / "source.json", lambda p: Path(p).write_text(text, encoding="utf-8"))


def _replace_optimum(staged, folder):
    """Move the staged files into optimum/ (files of the user's there stay); source.json goes
    first and comes back last, so a kill midway leaves an optimum/ that is made again."""
    folder.mkdir(exist_ok=True)
    (folder / "source.json").unlink(missing_ok=True)
    for name in OPTIMUM_FILES:
        if name != "source.json":
            os.replace(staged / name, folder / name)
    os.replace(staged / "source.json", folder / "source.json")
    shutil.rmtree(staged, ignore_errors=True)


def _write_optimum(context, best, out_dir):
    from ..rover.outputs import write_run
    from ..rover.simulate import simulate

    config = context.config
    params = [best[name] for name in config.space.columns]
    # the optimum's own swept gains, if any: the run its sweep row records
    result = simulate(config.rover_for(params), config.medium, config.command(params), context.task, context.settings,
                      wheels=context.wheels, allow_out_of_range=config.space.allow_out_of_range)
    gains = config.space.gains_of(params)
    write_run(result, context.task, out_dir, extra={"gains": gains} if gains else None)


def save_figure(fig, path):
    """``fig`` written to ``path`` as PNG (110 dpi), atomically."""
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=110))


def runs_note(store, config, base):
    """One line where the runs asked for (``config.samples``) are not the whole design the
    folder had (``base``: its configuration before this command, or None), else None."""
    runs = int(store.manifest["runs"])
    if config.samples < runs:
        return (f"selection over the first {config.samples} of the {runs} runs of {store.dir} "
                "(the others stay stored)")
    if base is not None and base.samples < config.samples:
        return f"sweep grown from {base.samples} to {config.samples} runs (the first {base.samples} kept)"
    return None


def summary_lines(record, refined=None):
    """Human-readable lines for a selection (stderr-free: the CLI prints them on stdout)."""
    lines = []
    runs = f"{record['finished_runs']} of {record['design_runs']} runs finished"
    if record.get("stored_design_runs", record["design_runs"]) > record["design_runs"]:
        runs += f" (the first {record['design_runs']} of {record['stored_design_runs']} in the folder)"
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
        if record.get("gains"):
            lines.append(f"              gains {sel.gains_text(record['gains'])} (swept, [controller])")
    if refined and refined.get("refined"):
        r = refined["refined"]
        imp = refined["improvement_rel"]
        lines.append(f"refined       E_dist {r['e_dist_J_per_m']:.1f} J/m, eps_RMS {1e3 * r['eps_rms_m']:.1f} mm: "
                     f"{100 * (imp or 0.0):.2f} % below the best sample, {refined['extra_simulations']} extra simulations")
    return lines
