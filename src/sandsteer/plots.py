"""Figures of a run, and the figure every figure function starts from. Each function takes
results the library already computed and an optional ``ax``; none computes physics.

Figures are made by :func:`new_figure`: a Matplotlib ``Figure`` drawn by the Agg canvas, without
pyplot, so that making one needs no display, chooses no backend and leaves the caller's (a
notebook's) as it was; it is freed like any object once unreferenced (nothing to close).
"""

import numpy as np

WHEEL_LABELS = ("FL", "FR", "RL", "RR")


def new_figure(figsize, layout="constrained"):
    """A new Figure of ``figsize`` (width, height) [inch] with its own Agg canvas (PNG, SVG and
    the rest save without pyplot); ``layout``: Matplotlib's layout engine ("constrained", or
    None for none)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def force_figure(trajectory, task=None):
    """Per-wheel F_x, F_y, F_z in the body frame over time for the four wheels, and the CoM
    path (the study's force figure). ``trajectory`` maps column names to arrays."""
    fig = new_figure((11, 7))
    axes = fig.subplots(2, 2)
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
        ax = new_figure((5, 5), layout=None).subplots()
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
    fig = new_figure((11, 5))
    a, b = fig.subplots(1, 2)
    path_axes(trajectory, task, a)
    b.plot(trajectory["time_s"], np.asarray(error_m) * 1e3)
    b.set_xlabel("time [s]")
    b.set_ylabel("distance to the arc [mm]")
    b.grid(alpha=0.3)
    return fig
