"""The folders ``sandsteer evaluate --out`` and ``sandsteer calibrate --out`` write (SPEC §8).

Every file goes to a temporary name in the folder and is renamed into place (``files.atomic_write``):
a reader never sees a half-written file, and a failure leaves the previous version whole.

evaluate: ``trials.csv`` and ``trials.parquet`` (one row per trial), ``groups.csv`` and
``groups.md`` (mean and std per group), ``savings.csv`` (FS vs DS per radius), ``errors.parquet``
(source measured|simulated, trial, group, time_s, error_m: each trial's error over time, and
each simulated configuration's), ``bands.parquet`` (group,
time_s, mean_m, std_m, n), ``paths.parquet`` (trial, group, time_s, x_m, y_m, and the simulated
paths with source "simulated"), ``summary.json``, ``paths.png`` and ``errors.png``.
calibrate: ``medium.toml``, ``rover.toml``, ``fit.json`` and ``currents.png`` (motor fits).
"""

from pathlib import Path

from ..files import atomic_write
from ..jsonout import dumps
from ..rover.outputs import prepare_out_dir

EVALUATE_FILES = ("trials.csv", "trials.parquet", "groups.csv", "groups.md", "savings.csv", "errors.parquet",
                  "bands.parquet", "paths.parquet", "summary.json")
CALIBRATE_FILES = ("medium.toml", "rover.toml", "fit.json")


def json_text(record):
    """Strict JSON (no NaN or infinity: null) of a record, with a final newline."""
    return dumps(record, indent=2) + "\n"


def _text(out, name, text):
    atomic_write(out / name, lambda p: Path(p).write_text(text, encoding="utf-8"))


def _figure(out, name, fig):
    atomic_write(out / name, lambda p: fig.savefig(p, format="png", dpi=110))


def _fmt(mean, std, scale=1.0, digits=".1f"):
    if mean is None:
        return "n/a"
    text = format(mean * scale, digits)
    return text if std is None else f"{text} ± {format(std * scale, digits)}"


def groups_markdown(rows, savings):
    """The group table in Markdown: eps_RMS [mm], eps_RMS/R [%], E_dist [J/m] as mean ± std,
    then the FS-vs-DS saving per radius."""
    has_sim = any("sim_eps_rms_m" in r for r in rows)
    head = "| group | strategy | R [m] | n | eps_RMS [mm] | eps_RMS/R [%] | E_dist [J/m] | D [m] |"
    rule = "|---|---|---|---|---|---|---|---|"
    if has_sim:
        head += " simulated eps_RMS [mm] | simulated E_dist [J/m] |"
        rule += "---|---|"
    lines = [head, rule]
    for r in rows:
        line = (f"| {r['group']} | {(r['strategy'] or 'n/a').upper()} | {r['radius_m']:g} | {r['n']} | "
                f"{_fmt(r['eps_rms_m_mean'], r['eps_rms_m_std'], 1e3)} | "
                f"{_fmt(r['eps_rms_rel_mean'], r['eps_rms_rel_std'], 100, '.2f')} | "
                f"{_fmt(r['e_dist_J_per_m_mean'], r['e_dist_J_per_m_std'])} | "
                f"{_fmt(r['distance_m_mean'], r['distance_m_std'], 1.0, '.3f')} |")
        if has_sim:
            line += (f" {_fmt(r.get('sim_eps_rms_m'), None, 1e3)} | "
                     f"{_fmt(r.get('sim_e_dist_J_per_m'), None)} |")
        lines.append(line)
    if savings:
        lines += ["", "| R [m] | FS group | DS group | E_dist FS [J/m] | E_dist DS [J/m] | FS saving [%] |",
                  "|---|---|---|---|---|---|"]
        for s in savings:
            lines.append(f"| {s['radius_m']:g} | {s['fs_group']} | {s['ds_group']} | {s['e_dist_fs_J_per_m']:.1f} | "
                         f"{s['e_dist_ds_J_per_m']:.1f} | {_fmt(s['saving_rel'], s['saving_rel_std'], 100)} |")
    return "\n".join(lines) + "\n"


def write_evaluation(out_dir, report, figures=True):
    """Write the evaluation ``report`` (from :func:`sandsteer.experiments.run.evaluate_trials`)
    into out_dir; returns the paths written."""
    import pandas as pd

    out = prepare_out_dir(out_dir)
    trials = pd.DataFrame([{**row, "warnings": "; ".join(row.get("warnings", ()))} for row in report["trials"]])
    atomic_write(out / "trials.csv", lambda p: trials.to_csv(p, index=False))
    atomic_write(out / "trials.parquet", lambda p: trials.to_parquet(p, index=False))
    groups = pd.DataFrame(report["groups"])
    atomic_write(out / "groups.csv", lambda p: groups.to_csv(p, index=False))
    _text(out, "groups.md", groups_markdown(report["groups"], report["savings"]))
    savings = pd.DataFrame(report["savings"], columns=["radius_m", "fs_group", "ds_group", "e_dist_fs_J_per_m",
                                                       "e_dist_ds_J_per_m", "saving_rel", "saving_rel_std"])
    atomic_write(out / "savings.csv", lambda p: savings.to_csv(p, index=False))
    errors = pd.concat([pd.DataFrame({"source": "measured", "trial": name, "group": group, "time_s": t, "error_m": e})
                        for name, group, t, e in report["errors"]]
                       + [pd.DataFrame({"source": "simulated", "trial": "", "group": group, "time_s": t, "error_m": e})
                          for group, (t, e) in report["simulated_errors"].items()], ignore_index=True)
    atomic_write(out / "errors.parquet", lambda p: errors.to_parquet(p, index=False))
    bands = pd.concat([pd.DataFrame({"group": g, **{k: b[k] for k in ("time_s", "mean_m", "std_m", "n")}})
                       for g, b in report["bands"].items()], ignore_index=True)
    atomic_write(out / "bands.parquet", lambda p: bands.to_parquet(p, index=False))
    frames = [pd.DataFrame({"source": "measured", "trial": name, "group": group, "time_s": t, "x_m": xy[:, 0],
                            "y_m": xy[:, 1]}) for name, group, t, xy in report["paths"]]
    frames += [pd.DataFrame({"source": "simulated", "trial": "", "group": group, "time_s": t, "x_m": xy[:, 0],
                             "y_m": xy[:, 1]}) for group, (t, xy) in report["simulated_paths"].items()]
    paths = pd.concat(frames, ignore_index=True)
    atomic_write(out / "paths.parquet", lambda p: paths.to_parquet(p, index=False))
    summary = {k: report[k] for k in ("trials", "groups", "savings", "path_spacing_m", "aligned", "simulated")}
    _text(out, "summary.json", json_text(summary))
    written = [out / n for n in EVALUATE_FILES]
    if figures:
        from .figures import error_bands_figure, paths_figure

        radius_of = {r["group"]: r["radius_m"] for r in report["groups"]}
        series = {}
        for name, group, t, e in report["errors"]:
            series.setdefault(group, []).append((t, e))
        _figure(out, "paths.png", paths_figure([(n, g, xy) for n, g, _, xy in report["paths"]], radius_of,
                                               {g: xy for g, (_, xy) in report["simulated_paths"].items()}))
        _figure(out, "errors.png", error_bands_figure(report["bands"], series, report["simulated_errors"]))
        written += [out / "paths.png", out / "errors.png"]
    else:  # no stale figures of an earlier evaluation beside the new tables
        for name in ("paths.png", "errors.png"):
            (out / name).unlink(missing_ok=True)
    return written


def write_calibration(out_dir, report, figures=True):
    """Write medium.toml, rover.toml (readable by ``simulate --medium/--rover`` and ``optimize``),
    fit.json and, after a motor fit, currents.png; returns the paths written."""
    out = prepare_out_dir(out_dir)
    _text(out, "medium.toml", report["medium"].to_toml())
    _text(out, "rover.toml", report["rover"].to_toml())
    _text(out, "fit.json", json_text(report["record"]))
    written = [out / n for n in CALIBRATE_FILES]
    if figures and report.get("currents") is not None:
        from .figures import current_fit_figure

        c = report["currents"]
        _figure(out, "currents.png", current_fit_figure(c["trial"], c["measured_A"], c["before_A"], c["after_A"]))
        written.append(out / "currents.png")
    else:  # no stale figure of an earlier fit beside the new one
        (out / "currents.png").unlink(missing_ok=True)
    return written
