"""Figures of trials (SPEC §8). Each takes what :mod:`.evaluate` computed and an optional
``ax``; none computes physics."""

import numpy as np

from ..plots import new_figure
from ..task import ArcTask


def paths_figure(paths, radius_of, simulated=None, ax=None):
    """Every trial's path against the reference arc, one panel per radius. paths: list of
    (trial name, group, (N, 2) xy [m]); radius_of: group -> radius [m]; simulated: group ->
    (M, 2) simulated xy [m] drawn dashed beside the measured ones. Returns the figure."""
    radii = sorted({radius_of[g] for _, g, _ in paths})
    if ax is None:
        fig = new_figure((5 * len(radii), 5))
        axes = fig.subplots(1, len(radii), squeeze=False)
        axes = axes[0]
    else:
        axes = np.atleast_1d(ax)
        fig = axes[0].figure
    groups = sorted({g for _, g, _ in paths})
    colours = {g: f"C{k % 10}" for k, g in enumerate(groups)}
    for a, radius in zip(axes, radii):
        arc = ArcTask(radius).points(1e-3)
        a.plot(arc[:, 0], arc[:, 1], "k--", lw=1, label=f"reference arc R = {radius:g} m")
        labelled = set()
        for name, group, xy in paths:
            if radius_of[group] != radius:
                continue
            a.plot(xy[:, 0], xy[:, 1], lw=1, color=colours[group], alpha=0.8,
                   label=None if group in labelled else f"{group} (measured)")
            labelled.add(group)
        for group, xy in (simulated or {}).items():
            if radius_of.get(group) == radius:
                a.plot(xy[:, 0], xy[:, 1], ls=":", lw=2, color=colours.get(group, "k"), label=f"{group} (simulated)")
        a.set_xlabel("X [m]")
        a.set_ylabel("Y [m]")
        a.set_aspect("equal", adjustable="datalim")
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    return fig


def error_bands_figure(bands, series=None, simulated=None, ax=None):
    """Distance to the arc over time: each group's mean with its +-1 sigma band (from
    :func:`.evaluate.group_error_bands`), the single trials faint (series: group -> list of
    (time_s, error_m)) and the simulated configurations dotted (simulated: group -> (time_s,
    error_m)). Returns the figure."""
    if ax is None:
        ax = new_figure((8, 5)).subplots()
    for k, (group, b) in enumerate(bands.items()):
        colour = f"C{k % 10}"
        for t, e in (series or {}).get(group, []):
            ax.plot(t, 1e3 * e, color=colour, lw=0.5, alpha=0.35)
        ax.plot(b["time_s"], 1e3 * b["mean_m"], color=colour, lw=1.8, label=f"{group} mean (n = {int(b['n'].max())})")
        ok = np.isfinite(b["std_m"])
        if ok.any():
            ax.fill_between(b["time_s"][ok], 1e3 * (b["mean_m"] - b["std_m"])[ok], 1e3 * (b["mean_m"] + b["std_m"])[ok],
                            color=colour, alpha=0.2, lw=0)
        if group in (simulated or {}):
            t, e = simulated[group]
            ax.plot(t, 1e3 * np.asarray(e), color=colour, ls=":", lw=2, label=f"{group} simulated")
    ax.set_xlabel("time since start [s]")
    ax.set_ylabel("distance to the arc [mm]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax.figure


def current_fit_figure(names, measured, before, after, ax=None):
    """Measured and modelled bin-mean supply currents [A], before and after the motor fit,
    trial after trial (names: one label per bin). Returns the figure."""
    if ax is None:
        ax = new_figure((9, 4.5)).subplots()
    x = np.arange(len(measured))
    ax.plot(x, measured, "k.", ms=3, label="measured")
    ax.plot(x, before, lw=1, label="model before")
    ax.plot(x, after, lw=1, label="model after")
    for k in range(1, len(names)):
        if names[k] != names[k - 1]:
            ax.axvline(k - 0.5, color="0.7", lw=0.8)
    ax.set_xlabel("current bin (trials in order)")
    ax.set_ylabel("supply current [A]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax.figure
