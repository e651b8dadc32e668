"""The report's figures, drawn from the stored records with the project's plotting helpers.

Nothing is simulated. What a figure needs beyond the stored numbers is geometry: the reference
arc (``ArcTask.points``), the distance of a stored path to it (``task.error_along_path_m``, as
``simulate`` draws in trajectory.png), and a wheel mesh built from the rover TOML a manifest
recorded (the generators are cheap; a mesh file that is gone is reported in place).
"""

import math
import re
from collections import Counter
from dataclasses import dataclass, replace

import numpy as np

from ..optimize.figures import sweep_scatter
from ..plots import force_figure, new_figure
from ..task import ArcTask, error_along_path_m
from .sources import toml_table, wheel_text
from .tables import _sweeps

LARGE_SWEEP = 1000  # runs above which a scatter's points are drawn as a raster, translucent


@dataclass(frozen=True)
class Figure:
    """A figure to write: ``key`` names its files (key.png, key.svg), ``fig`` the matplotlib
    figure, or None with ``note`` saying why it could not be drawn."""

    key: str
    title: str
    caption: str
    fig: object = None
    note: str = ""


def slug(text):
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower() or "x"


def plain(text):
    """``text`` (a folder or trial name) for matplotlib as it is: a pair of ``$`` would be read as
    mathtext, and one that does not parse stops the figure from being drawn."""
    return str(text).replace("$", r"\$")


def force_figures(sources):
    """The study's force figure (per-wheel F_x, F_y, F_z and the CoM path) for every simulation
    and sweep optimum."""
    sims = [s for s in sources if s.kind == "simulation"]
    sims += [w.optimum for w in _sweeps(sources) if w.optimum is not None]
    out = []
    for sim in sims:
        s = sim.summary
        fig = force_figure(sim.trajectory, ArcTask(float(s["radius_m"])))
        fig.suptitle(f"{plain(sim.label)}: steering {s['steer_deg'][0]:g}/{s['steer_deg'][1]:g} deg, wheels "
                     + "/".join(f"{r:.2f}" for r in s["wheel_rpm"]) + " RPM", fontsize=10)
        out.append(Figure(f"forces-{slug(sim.label)}", f"Forces and path: {sim.label}",
                          "Sand force on each wheel in the body frame over time, and the CoM path against the arc.", fig))
    return out


def results_figure(sources):
    """Paths against the reference arcs (top row) and the distance to the arc over time with the
    ±1σ bands of trial groups (bottom row), one column per radius: every configuration."""
    paths, errors, bands = [], [], []  # (radius, label, style, xy) / (radius, label, style, t, e) / (radius, label, band)
    for sim in [s for s in sources if s.kind == "simulation"] + [w.optimum for w in _sweeps(sources) if w.optimum]:
        radius = float(sim.summary["radius_m"])
        xy = np.column_stack([sim.trajectory["x_m"], sim.trajectory["y_m"]])
        paths.append((radius, plain(sim.label), "sim", xy))
        errors.append((radius, plain(sim.label), "sim", sim.trajectory["time_s"], error_along_path_m(ArcTask(radius), xy)))
    for ev in (s for s in sources if s.kind == "evaluation"):
        radius_of = dict(zip(ev.groups["group"], ev.groups["radius_m"].astype(float)))
        if ev.paths is not None:
            for (source, trial, group), part in ev.paths.groupby(["source", "trial", "group"], sort=False):
                style = "meas" if source == "measured" else "sim"
                label = plain(f"{ev.label} {trial}" if style == "meas" else f"{ev.label} {group} simulated")
                paths.append((radius_of[group], label, style, part[["x_m", "y_m"]].to_numpy()))
        if ev.errors is not None:
            for (source, trial, group), part in ev.errors.groupby(["source", "trial", "group"], sort=False):
                if source == "simulated":
                    errors.append((radius_of[group], plain(f"{ev.label} {group} simulated"), "sim",
                                   part["time_s"].to_numpy(), part["error_m"].to_numpy()))
                else:
                    errors.append((radius_of[group], trial, "trial", part["time_s"].to_numpy(), part["error_m"].to_numpy()))
        if ev.bands is not None:
            for group, part in ev.bands.groupby("group", sort=False):
                bands.append((radius_of[group], plain(f"{ev.label} {group}"), part))
    radii = sorted({p[0] for p in paths} | {b[0] for b in bands})
    if not radii:
        return Figure("results", "Paths and tracking error", "", None,
                      "no simulation, sweep optimum or trial among the inputs: no path to draw")
    fig = new_figure((5.5 * len(radii), 9.5))
    axes = fig.subplots(2, len(radii), squeeze=False)
    for j, radius in enumerate(radii):
        top, bottom = axes[0, j], axes[1, j]
        arc = ArcTask(radius).points(1e-3)
        top.plot(arc[:, 0], arc[:, 1], "k--", lw=1, label=f"reference arc R = {radius:g} m")
        colours = {}
        for r, label, style, xy in (p for p in paths if math.isclose(p[0], radius)):
            key = label.rsplit(" ", 1)[0] if style == "meas" else label
            colour = colours.setdefault(key, f"C{len(colours) % 10}")
            top.plot(xy[:, 0], xy[:, 1], lw=0.8 if style == "meas" else 1.6,
                     alpha=0.7 if style == "meas" else 1.0, color=colour, label=label)
        for k, (r, label, band) in enumerate(b for b in bands if math.isclose(b[0], radius)):
            colour = f"C{(k + 5) % 10}"
            t, mean, std = (band[c].to_numpy(float) for c in ("time_s", "mean_m", "std_m"))
            bottom.plot(t, 1e3 * mean, color=colour, lw=1.8, label=f"{label} mean (n = {int(band['n'].max())})")
            ok = np.isfinite(std)
            if ok.any():
                bottom.fill_between(t[ok], 1e3 * (mean - std)[ok], 1e3 * (mean + std)[ok], color=colour, alpha=0.25,
                                    lw=0, label=f"{label} ±1σ")
        for r, label, style, t, e in (x for x in errors if math.isclose(x[0], radius)):
            if style == "trial":
                bottom.plot(t, 1e3 * e, color="0.5", lw=0.5, alpha=0.6)
            else:
                bottom.plot(t, 1e3 * e, lw=1.4, ls=":", label=label)
        top.set_xlabel("X [m]")
        top.set_ylabel("Y [m]")
        top.set_aspect("equal", adjustable="datalim")
        top.set_title(f"R = {radius:g} m")
        bottom.set_xlabel("time since start [s]")
        bottom.set_ylabel("distance to the arc [mm]")
        for a in (top, bottom):
            a.grid(alpha=0.3)
            a.legend(fontsize=7)
    return Figure("results", "Paths and tracking error",
                  "Top: every configuration's path against its reference arc. Bottom: distance to the arc over time; "
                  "trial groups as mean with a ±1σ band (single trials grey), simulations dotted.", fig)


def scatter_figures(sources):
    """Each sweep's eps_RMS against E_dist with the feasible set, threshold and optimum."""
    from ..optimize import select as sel

    out = []
    for w in _sweeps(sources):
        key = f"scatter-{slug(w.label)}"
        title = f"Sweep: {w.label}"
        if not len(w.results) or w.best is None:
            why = "no run has finished" if not len(w.results) else "no selection stored"
            out.append(Figure(key, title, "", None, f"{why}: no scatter"))
            continue
        selection = sel.select(w.results, w.best["eps_acc_m"], w.best["objective"], w.best["allow_incomplete"])
        front = w.pareto if w.pareto is not None else w.results.iloc[:0]
        fig = sweep_scatter(w.results, selection, front, w.best["eps_acc_m"],
                            prune_eps_m=w.identity.get("prune_eps_m") or None)
        for points in fig.axes[0].collections:  # thousands of runs: a raster layer, dots that show density
            if len(points.get_offsets()) > LARGE_SWEEP:
                points.set_rasterized(True)
                points.set_alpha(0.35)
        fig.axes[0].set_title(f"{plain(w.label)}: {w.strategy.upper()}, R = {w.radius_m:g} m", fontsize=10)
        note = "" if w.feasible else "no feasible run: the feasible set is empty and there is no optimum"
        out.append(Figure(key, title, f"{len(w.results)} stored runs; eps_acc = {1e3 * w.best['eps_acc_m']:g} mm "
                          f"({'incomplete runs allowed' if w.best['allow_incomplete'] else 'completed runs only'}).",
                          fig, note))
    return out


def wheel_figures(sources):
    """A render of each distinct wheel the recorded rovers name (a sweep's manifest, a
    simulation's summary.json, a calibration's rover.toml)."""
    from ..errors import InputError
    from ..rover.spec import rover_from_dict

    rovers = [(w.label, w.identity.get("rover_toml")) for w in _sweeps(sources)]
    rovers += [(s.label, s.rover_toml) for s in sources if s.kind == "simulation"]
    rovers += [(c.label, c.rover_toml) for c in sources if c.kind == "calibration"]
    wheels = {}  # the wheel table's items -> (rover TOML, folders using it)
    for label, text in rovers:
        wheel = toml_table(text).get("wheel")
        if isinstance(wheel, dict):
            wheels.setdefault(repr(sorted(wheel.items())), (text, []))[1].append(label)
    out = []
    for k, (text, users) in enumerate(wheels.values(), start=1):
        title = f"Wheel: {wheel_text(text)}"
        used = f"Used by {', '.join(users)}."
        try:
            mesh = rover_from_dict(toml_table(text), where=f"{users[0]} rover", recorded=True).wheel.mesh()
        except (InputError, OSError) as exc:
            out.append(Figure(f"wheel-{k}", title, used, None, f"cannot be drawn: {' '.join(str(exc).split())}"))
            continue
        out.append(Figure(f"wheel-{k}", title, f"{used} {len(mesh.faces)} triangles.",
                          _mesh_figure(mesh, plain(wheel_text(text)))))
    return out


def _wrap_items(text, width):
    """``text``, a comma-separated list, in lines of at most about ``width`` characters, broken
    after commas only (a parameter and its value stay together)."""
    lines = []
    for item in text.split(", "):
        if lines and len(lines[-1]) + 2 + len(item) <= width:
            lines[-1] += ", " + item
        else:
            if lines:
                lines[-1] += ","
            lines.append(item)
    return lines


def _mesh_figure(mesh, title):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = new_figure((6, 5.5), layout=None)
    ax = fig.add_subplot(projection="3d")
    corners = mesh.vertices[mesh.faces]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    light = np.array([0.4, -0.6, 0.7]) / np.linalg.norm([0.4, -0.6, 0.7])
    shade = 0.35 + 0.6 * np.clip(normals @ light, 0.0, 1.0)
    colours = np.column_stack([0.85 * shade, 0.7 * shade, 0.45 * shade, np.ones_like(shade)])
    poly = Poly3DCollection(1e3 * corners, facecolors=colours, edgecolors="none")
    poly.set_rasterized(True)  # keeps the SVG small for meshes of tens of thousands of triangles
    ax.add_collection3d(poly)
    lo, hi = 1e3 * mesh.vertices.min(axis=0), 1e3 * mesh.vertices.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=20, azim=-60)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y, axle [mm]")
    ax.set_zlabel("z [mm]")
    # a spiral wheel's parameters run past the picture's width on one line: wrapped, and the
    # axes lowered to leave the lines room
    lines = _wrap_items(title, 70) + [f"{len(mesh.faces)} triangles"]
    ax.set_title("\n".join(lines), fontsize=9)
    fig.subplots_adjust(top=0.98 - 0.035 * len(lines))
    return fig


def build_figures(sources):
    """Every figure of the report, in page order, grouped by section; each with its own key
    (folders whose names differ only in punctuation or case, "run 1" and "run-1", share a slug)."""
    groups = {"forces": force_figures(sources), "results": [results_figure(sources)],
              "sweeps": scatter_figures(sources), "wheels": wheel_figures(sources)}
    count, seen = Counter(f.key for g in groups.values() for f in g), Counter()
    for group in groups.values():
        for i, f in enumerate(group):
            if count[f.key] > 1:
                seen[f.key] += 1
                if seen[f.key] > 1:
                    group[i] = replace(f, key=f"{f.key}-{seen[f.key]}")
    return groups
