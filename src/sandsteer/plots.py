"""Figures. Each function takes results the library already computed and an optional ``ax``;
none computes physics."""

import numpy as np

from .select import OBJECTIVES, PARAMETERS

WHEEL_LABELS = ("FL", "FR", "RL", "RR")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def force_figure(trajectory, task=None):
    """Per-wheel F_x, F_y, F_z in the body frame over time for the four wheels, and the CoM
    path (the study's force figure). ``trajectory`` maps column names to arrays."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    t = trajectory["time_s"]
    for ax, comp in zip(axes.flat[:3], "xyz"):
        for w, label in zip(("fl", "fr", "rl", "rr"), WHEEL_LABELS):
            ax.plot(t, trajectory[f"{w}_force_{comp}_N"], lw=0.8, label=label)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"F_{comp} (body frame) [N]")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(ncol=4, fontsize=8)
    path_axes(trajectory, task, axes.flat[3])
    return fig


def path_axes(trajectory, task=None, ax=None):
    """CoM path (and the reference arc) in the horizontal plane."""
    if ax is None:
        ax = _pyplot().subplots(figsize=(5, 5))[1]
    if task is not None:
        arc = task.points()
        ax.plot(arc[:, 0], arc[:, 1], "k--", lw=1, label=f"reference arc R = {task.radius_m:g} m")
    ax.plot(trajectory["x_m"], trajectory["y_m"], lw=1.5, label="CoM path")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def trajectory_figure(trajectory, task, error_m):
    """Path against the reference arc, and the distance to the arc along the path."""
    plt = _pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 5), constrained_layout=True)
    path_axes(trajectory, task, a)
    b.plot(trajectory["time_s"], np.asarray(error_m) * 1e3)
    b.set_xlabel("time [s]")
    b.set_ylabel("distance to the arc [mm]")
    b.grid(alpha=0.3)
    return fig


# --- sweeps and selection (SPEC §7) ------------------------------------------------------------

PARAMETER_LABELS = dict(zip(PARAMETERS, ("FL steering [deg]", "FR steering [deg]", "FR speed ratio",
                                          "RL speed ratio", "RR speed ratio")))


def _ok_runs(results):
    return results[results["status"].eq("ok")]


def _figure_and_axes(ax, shape, figsize):
    """(figure, axes array of ``shape``) from the caller's axes, or new ones."""
    if ax is None:
        fig, axes = _pyplot().subplots(*shape, figsize=figsize, constrained_layout=True, squeeze=False)
        return fig, axes
    axes = np.asarray(ax, dtype=object)
    if axes.size != shape[0] * shape[1]:
        raise ValueError(f"expected {shape[0] * shape[1]} axes, got {axes.size}")
    axes = axes.reshape(shape)
    return axes.flat[0].figure, axes


def sweep_scatter(results, selection, front, eps_acc_m, ax=None):
    """eps_RMS [mm] against E_dist [J/m] of a sweep: every status-ok run faint, the feasible set
    (``selection.feasible``) highlighted, the eps_acc threshold, the optimum (``selection.best``)
    and the Pareto front (``front``, sorted by eps_RMS) as a step line. Returns the figure."""
    if ax is None:
        ax = _pyplot().subplots(figsize=(7, 5), constrained_layout=True)[1]
    column = OBJECTIVES[selection.objective]
    ok = _ok_runs(results)
    size = float(np.clip(3000.0 / max(1, len(ok)), 6.0, 30.0))  # visible for 10 runs, not a blot at 8,000
    eps_mm = 1e3 * ok["eps_rms_m"].to_numpy(float)
    ax.scatter(eps_mm, ok[column].to_numpy(float), s=size, c="0.55", alpha=0.5, lw=0,
               label=f"status ok ({len(ok)})")
    feasible = selection.feasible
    ax.scatter(1e3 * feasible["eps_rms_m"].to_numpy(float), feasible[column].to_numpy(float), s=1.5 * size,
               c="tab:blue", lw=0, label=f"feasible ({len(feasible)})")
    positive = eps_mm[np.isfinite(eps_mm) & (eps_mm > 0)]
    if len(positive) and positive.max() > 10.0 * positive.min():
        ax.set_xscale("log")  # a sweep's errors span millimetres to metres
    if len(front):
        ax.step(1e3 * front["eps_rms_m"].to_numpy(float), front[column].to_numpy(float), where="post",
                c="tab:orange", lw=1.2, label="Pareto front")
    ax.axvline(1e3 * eps_acc_m, c="k", ls="--", lw=1, label=f"eps_acc = {1e3 * eps_acc_m:g} mm")
    best = selection.best
    if best is not None:
        ax.plot(1e3 * best["eps_rms_m"], best[column], marker="*", ms=14, c="tab:red", ls="none",
                label=f"optimum (run {best['run_id']})")
    ax.set_xlabel("eps_RMS [mm]")
    ax.set_ylabel(f"E_dist, {selection.objective} [J/m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax.figure


def parameter_panels(results, objective="elec", ax=None):
    """Each of the five parameters against eps_RMS [mm] (top row) and E_dist [J/m] (bottom row),
    status-ok runs only. ``ax``: ten axes (2 x 5) to draw in, or None. Returns the figure."""
    fig, axes = _figure_and_axes(ax, (2, 5), (16, 6))
    column = OBJECTIVES[objective]
    ok = _ok_runs(results)
    for j, name in enumerate(PARAMETER_LABELS):
        x = ok[name].to_numpy(float)
        for i, (values, label) in enumerate(((1e3 * ok["eps_rms_m"].to_numpy(float), "eps_RMS [mm]"),
                                              (ok[column].to_numpy(float), f"E_dist, {objective} [J/m]"))):
            a = axes[i, j]
            a.scatter(x, values, s=float(np.clip(2000.0 / max(1, len(ok)), 4.0, 25.0)), alpha=0.5, lw=0)
            a.set_xlabel(PARAMETER_LABELS[name])
            if j == 0:
                a.set_ylabel(label)
            a.grid(alpha=0.3)
    return fig


def comparison_figure(rows, ax=None):
    """E_dist [J/m] of the FS and DS optima per radius as grouped bars, the FS saving written above
    each pair; a strategy without a feasible run shows no bar and "none". ``rows`` from
    ``select.comparison_rows``. Returns the figure."""
    if ax is None:
        ax = _pyplot().subplots(figsize=(7, 4.5), constrained_layout=True)[1]
    radii = sorted({r["radius_m"] for r in rows})
    by_key = {(r["radius_m"], r["strategy"]): r for r in rows}
    width = 0.38
    tops = []
    for k, (strategy, colour) in enumerate((("fs", "tab:blue"), ("ds", "tab:orange"))):
        for i, radius_m in enumerate(radii):
            r = by_key.get((radius_m, strategy))
            x = i + (k - 0.5) * width
            e = None if r is None else r.get("e_dist_J_per_m")
            if e is None or not np.isfinite(e):
                ax.text(x, 0.0, "none", ha="center", va="bottom", fontsize=8)
                continue
            ax.bar(x, e, width, color=colour, label=strategy.upper() if i == 0 else None)
            tops.append(e)
    top = max(tops, default=1.0)
    for i, radius_m in enumerate(radii):
        r = by_key.get((radius_m, "fs"))
        saving = None if r is None else r.get("saving_rel")
        pair = [by_key.get((radius_m, s), {}).get("e_dist_J_per_m") for s in ("fs", "ds")]
        y = max([v for v in pair if v is not None and np.isfinite(v)], default=0.0)
        text = "saving n/a" if saving is None else f"saving {100.0 * saving:.1f} %"
        ax.annotate(text, (i, y + 0.03 * top), ha="center", va="bottom", fontsize=8)
    ax.set_xticks(range(len(radii)), [f"R = {r:g} m" for r in radii])
    objectives = sorted({str(r.get("objective")) for r in rows})
    ax.set_ylabel(f"E_dist, {'/'.join(objectives)} [J/m]")
    ax.set_ylim(0.0, 1.15 * top if top > 0 else 1.0)
    ax.grid(axis="y", alpha=0.3)
    if tops:
        ax.legend(fontsize=8)
    return ax.figure
