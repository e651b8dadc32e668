"""Figures of a sweep and its selection (SPEC §7): the runs in (eps_RMS, E_dist) with the
feasible set, optimum and Pareto front; each parameter against both metrics; the FS-vs-DS
comparison. Each function takes results the library already computed and an optional ``ax``;
none computes physics. Figures are made without pyplot (:func:`sandsteer.plots.new_figure`)."""

import numpy as np

from ..plots import new_figure
from ..sweep.space import PARAMETERS
from .select import OBJECTIVES

PARAMETER_LABELS = dict(zip(PARAMETERS, ("FL steering [deg]", "FR steering [deg]", "FR speed ratio",
                                          "RL speed ratio", "RR speed ratio")))


def _ok_runs(results):
    return results[results["status"].eq("ok")]


def _pruned_runs(results):
    return results[results["status"].eq("pruned")] if len(results) else results


def _finite_xy(x, y):
    keep = np.isfinite(x) & np.isfinite(y)
    return x[keep], y[keep]


def _figure_and_axes(ax, shape, figsize):
    """(figure, axes array of ``shape``) from the caller's axes, or new ones."""
    if ax is None:
        fig = new_figure(figsize)
        return fig, fig.subplots(*shape, squeeze=False)
    axes = np.asarray(ax, dtype=object)
    if axes.size != shape[0] * shape[1]:
        raise ValueError(f"expected {shape[0] * shape[1]} axes, got {axes.size}")
    axes = axes.reshape(shape)
    return axes.flat[0].figure, axes


#: Marks of the runs that are not status-ok-and-completed: what the legend says of them.
INCOMPLETE_LABEL = "did not complete"
PRUNED_MARKER = ">"  # pruned: eps_RMS is beyond the bound, to the right
PRUNED_ALPHA = 0.35


def _pruned_label(count, prune_eps_m):
    bound = "" if prune_eps_m is None else f": eps_RMS > {1e3 * prune_eps_m:g} mm"
    return f"pruned ({count}){bound}, part run"


def sweep_scatter(results, selection, front, eps_acc_m, ax=None, prune_eps_m=None):
    """eps_RMS [mm] against E_dist [J/m] of a sweep: the status-ok runs that completed the sector
    faint; those that did not complete (never feasible unless incomplete runs are allowed) with
    their own mark and legend entry; the feasible set (``selection.feasible``) highlighted; the
    pruned runs faded, at the eps_RMS and E_dist of the part they ran (a pruned run stopped once
    its eps_RMS over the whole run was certain to exceed ``prune_eps_m`` [m], the bound its
    legend entry states; the part run's eps_RMS is at least that); the eps_acc threshold, the
    optimum (``selection.best``) and the Pareto front (``front``, sorted by eps_RMS) as a step
    line. With nothing to draw, the axes say so. Returns the figure."""
    if ax is None:
        ax = new_figure((7, 5)).subplots()
    column = OBJECTIVES[selection.objective]
    ok = _ok_runs(results)
    done = ok[ok["completed"].eq(True)] if len(ok) else ok
    incomplete = ok[~ok["completed"].eq(True)] if len(ok) else ok
    pruned = _pruned_runs(results)
    shown = len(ok) + len(pruned)
    size = float(np.clip(3000.0 / max(1, shown), 6.0, 30.0))  # visible for 10 runs, not a blot at 8,000
    xs, ys = [], []

    def points(frame):
        x, y = _finite_xy(1e3 * frame["eps_rms_m"].to_numpy(float), frame[column].to_numpy(float))
        xs.append(x)
        ys.append(y)
        return x, y

    ax.scatter(*points(done), s=size, c="0.55", alpha=0.5, lw=0, label=f"status ok, completed ({len(done)})")
    feasible = selection.feasible
    ax.scatter(*points(feasible), s=1.5 * size, c="tab:blue", lw=0, label=f"feasible ({len(feasible)})")
    if len(incomplete):
        ax.scatter(*points(incomplete), s=1.2 * size, marker="x", c="tab:purple", lw=1.0,
                   label=f"status ok, {INCOMPLETE_LABEL} ({len(incomplete)})")
    if len(pruned):
        ax.scatter(*points(pruned), s=1.2 * size, marker=PRUNED_MARKER, c="tab:brown", alpha=PRUNED_ALPHA, lw=0,
                   label=_pruned_label(len(pruned), prune_eps_m))
    x_all, y_all = np.concatenate(xs), np.concatenate(ys)
    positive = x_all[x_all > 0]
    if len(positive) and positive.max() > 10.0 * positive.min():
        ax.set_xscale("log")  # a sweep's errors span millimetres to metres
    if front is not None and len(front):
        ax.step(1e3 * front["eps_rms_m"].to_numpy(float), front[column].to_numpy(float), where="post",
                c="tab:orange", lw=1.2, label="Pareto front")
    same_bound = prune_eps_m is not None and np.isclose(prune_eps_m, eps_acc_m, rtol=1e-9, atol=0.0)
    ax.axvline(1e3 * eps_acc_m, c="k", ls="--", lw=1,
               label=f"eps_acc = {1e3 * eps_acc_m:g} mm" + (" (the pruning bound)" if same_bound and len(pruned) else ""))
    if prune_eps_m and len(pruned) and not same_bound:
        ax.axvline(1e3 * prune_eps_m, c="tab:brown", ls=":", lw=1, label=f"pruning bound {1e3 * prune_eps_m:g} mm")
    best = selection.best
    if best is not None:
        ax.plot(1e3 * best["eps_rms_m"], best[column], marker="*", ms=14, c="tab:red", ls="none",
                label=f"optimum (run {best['run_id']})")
    if not len(y_all):
        ax.set_ylim(0.0, 1.0)
        ax.set_yticks([])
        failed = len(results) - shown
        ax.text(0.5, 0.5, f"no run to draw: {len(results)} runs, {failed} failed" if len(results) else "no run to draw",
                transform=ax.transAxes, ha="center", va="center", fontsize=9)
    ax.set_xlabel("eps_RMS [mm]")
    ax.set_ylabel(f"E_dist, {selection.objective} [J/m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax.figure


def parameter_panels(results, objective="elec", ax=None):
    """Each of the five parameters, and each swept [controller] gain (its ``gain_NAME`` column),
    against eps_RMS [mm] (top row) and E_dist [J/m] (bottom row): the status-ok runs, and the
    pruned runs faded (their part run's values, see :func:`sweep_scatter`). ``ax``: 2 x (5 +
    gains) axes to draw in (ten without gains), or None. Returns the figure."""
    labels = dict(PARAMETER_LABELS)
    labels.update({c: f"{c[len('gain_'):]} (swept gain)" for c in results.columns if str(c).startswith("gain_")})
    fig, axes = _figure_and_axes(ax, (2, len(labels)), (3.2 * len(labels), 6))
    column = OBJECTIVES[objective]
    ok = _ok_runs(results)
    pruned = _pruned_runs(results)
    size = float(np.clip(2000.0 / max(1, len(ok) + len(pruned)), 4.0, 25.0))
    for j, name in enumerate(labels):
        for i, (key, scale, label) in enumerate((("eps_rms_m", 1e3, "eps_RMS [mm]"),
                                                 (column, 1.0, f"E_dist, {objective} [J/m]"))):
            a = axes[i, j]
            a.scatter(ok[name].to_numpy(float), scale * ok[key].to_numpy(float), s=size, alpha=0.5, lw=0,
                      label=f"status ok ({len(ok)})")
            if len(pruned):
                a.scatter(pruned[name].to_numpy(float), scale * pruned[key].to_numpy(float), s=size,
                          marker=PRUNED_MARKER, c="tab:brown", alpha=PRUNED_ALPHA, lw=0,
                          label=_pruned_label(len(pruned), None))
            a.set_xlabel(labels[name])
            if j == 0:
                a.set_ylabel(label)
            a.grid(alpha=0.3)
    if len(pruned):
        axes[0, 0].legend(fontsize=7)
    return fig


def comparison_figure(rows, ax=None):
    """E_dist [J/m] of the FS and DS optima per radius as grouped bars, the FS saving written above
    each pair; a strategy without a feasible run shows no bar and "none" at the foot of its slot.
    With no feasible run at all there is no energy axis, and the axes say so. ``rows`` from
    ``compare.comparison_rows``. Returns the figure."""
    import matplotlib.transforms as mtransforms

    if ax is None:
        ax = new_figure((7, 4.5)).subplots()
    radii = sorted({r["radius_m"] for r in rows})
    by_key = {(r["radius_m"], r["strategy"]): r for r in rows}
    width = 0.38
    foot = mtransforms.blended_transform_factory(ax.transData, ax.transAxes)  # x in data, y in the axes
    tops = []
    for k, (strategy, colour) in enumerate((("fs", "tab:blue"), ("ds", "tab:orange"))):
        for i, radius_m in enumerate(radii):
            r = by_key.get((radius_m, strategy))
            x = i + (k - 0.5) * width
            e = None if r is None else r.get("e_dist_J_per_m")
            if e is None or not np.isfinite(e):
                ax.text(x, 0.02, f"{strategy.upper()}: none", ha="center", va="bottom", fontsize=8, transform=foot)
                continue
            ax.bar(x, e, width, color=colour, label=strategy.upper() if not any(
                p.get_label() == strategy.upper() for p in ax.containers) else None)
            tops.append(e)
    top = max(tops, default=0.0)
    for i, radius_m in enumerate(radii):
        r = by_key.get((radius_m, "fs"))
        saving = None if r is None else r.get("saving_rel")
        pair = [by_key.get((radius_m, s), {}).get("e_dist_J_per_m") for s in ("fs", "ds")]
        pair = [v for v in pair if v is not None and np.isfinite(v)]
        text = "saving n/a" if saving is None else f"saving {100.0 * saving:.1f} %"
        if pair:
            ax.annotate(text, (i, max(pair) + 0.03 * top), ha="center", va="bottom", fontsize=8)
        else:  # no bar to stand on: above the "none" marks
            ax.text(i, 0.12, text, ha="center", va="bottom", fontsize=8, transform=foot)
    ax.set_xticks(range(len(radii)), [f"R = {r:g} m" for r in radii])
    ax.set_xlim(-0.6, max(len(radii), 1) - 0.4)  # room for both slots of every radius
    objectives = sorted({str(r.get("objective")) for r in rows})
    if tops:
        ax.set_ylabel(f"E_dist, {'/'.join(objectives)} [J/m]")
        ax.set_ylim(0.0, 1.15 * top if top > 0 else 1.0)
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=8)
    else:
        ax.set_yticks([])
        ax.text(0.5, 0.5, "no feasible run for either strategy: nothing to compare" if rows else "no sweep to compare",
                transform=ax.transAxes, ha="center", va="center", fontsize=9)
    return ax.figure
