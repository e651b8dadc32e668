"""The report's tables, built from the source records (no simulation, no new metric), each
written as HTML, CSV and Markdown.

Numbers keep the value stored in the source file, only converted to the column's unit (the
fraction eps_RMS/R and the saving become per cent); the precision is fixed per column:

    R [m] 2 decimals; steering [deg] 1; wheel speeds [RPM] 2; eps_RMS [m] 5 (0.01 mm);
    eps_RMS/R [%] 2; E_dist electrical [J/m] 1, mechanical 2; saving [%] 1.

CSV files keep the full stored precision in the same units; HTML cells carry it too, as
``data-value`` (and ``data-std`` beside a mean), so the page can be checked against its files.
"""

import html
import math
from dataclasses import dataclass

from .sources import finite, toml_table, wheel_text

NA = "n/a"


@dataclass(frozen=True)
class Column:
    """A table column: ``name`` in CSV and data attributes, ``header`` for people, ``spec`` the
    format of a number (None: text), ``std`` the name of the column with its ± std, if any."""

    name: str
    header: str
    spec: str | None = None
    std: str | None = None


@dataclass(frozen=True)
class Table:
    """Rows (dicts by column name, std columns included) under a title; ``key`` names the files."""

    key: str
    title: str
    columns: tuple
    rows: tuple
    caption: str = ""

    def csv_columns(self):
        names = []
        for c in self.columns:
            names.append(c.name)
            if c.std:
                names.append(c.std)
        return names

    def frame(self):
        import pandas as pd

        return pd.DataFrame([{n: row.get(n) for n in self.csv_columns()} for row in self.rows],
                            columns=self.csv_columns())

    def text(self, row, column):
        """The cell as a person reads it: the number at the column's precision (± its std)."""
        value = row.get(column.name)
        if column.spec is None:
            return NA if value is None else str(value)
        if finite(value) is None:
            return NA
        text = format(value, column.spec)
        std = finite(row.get(column.std)) if column.std else None
        return text if std is None else f"{text} ± {format(std, column.spec)}"

    def markdown(self):
        head = "| " + " | ".join(md_escape(c.header) for c in self.columns) + " |"
        rule = "|" + "|".join("---" for _ in self.columns) + "|"
        body = ["| " + " | ".join(md_escape(self.text(r, c)) for c in self.columns) + " |" for r in self.rows]
        return "\n".join([f"**{self.title}**", "", head, rule, *body]) + "\n"

    def html(self):
        esc = html.escape
        head = "".join(f"<th scope=\"col\">{esc(c.header)}</th>" for c in self.columns)
        body = []
        for row in self.rows:
            cells = []
            for c in self.columns:
                attrs = f' data-col="{esc(c.name)}"'
                if c.spec is not None and finite(row.get(c.name)) is not None:
                    attrs += f' data-value="{float(row[c.name])!r}" class="num"'
                    if c.std and finite(row.get(c.std)) is not None:
                        attrs += f' data-std="{float(row[c.std])!r}"'
                cells.append(f"<td{attrs}>{esc(self.text(row, c))}</td>")
            body.append("<tr>" + "".join(cells) + "</tr>")
        caption = f"<caption>{esc(self.caption)}</caption>" if self.caption else ""
        return (f'<table id="table-{esc(self.key)}" data-table="{esc(self.key)}">{caption}<thead><tr>{head}</tr></thead>'
                f"<tbody>{''.join(body)}</tbody></table>")


# Markdown would read these in a folder or trial name as markup, or as HTML (``<b>``, ``&amp;``)
_MD_SPECIAL = str.maketrans({c: "\\" + c for c in "\\`*[]<>&|"})


def md_escape(text):
    """``text`` as literal Markdown: backslash before each character a renderer reads as markup."""
    return text.translate(_MD_SPECIAL)


def _pct(value):
    value = finite(value)
    return None if value is None else 100.0 * value


def _sweeps(sources):
    """Every sweep, those inside compare folders included, in the order met."""
    out = []
    for s in sources:
        if s.kind == "sweep":
            out.append(s)
        elif s.kind == "compare":
            out.extend(s.sweeps)
    return out


# --- configurations: one per sweep optimum, simulation and trial group -------------------------


def configurations(sources):
    """Dicts with label, source, kind, radius_m, strategy, steering and speeds, and the
    simulated (sim_*) and measured (meas_*) metrics that the files hold for it."""
    configs = []
    for sweep in _sweeps(sources):
        best = sweep.best or {}
        row = {"label": f"{sweep.strategy.upper()} optimum", "source": sweep.label, "kind": "sweep optimum",
               "radius_m": sweep.radius_m, "strategy": sweep.strategy.upper()}
        if sweep.feasible:
            row.update(_settings(best["steer_deg"], best["rpm"]))
            row.update(sim_eps_m=best.get("eps_rms_m"), sim_eps_rel_pct=_pct(best.get("eps_rms_rel")),
                       sim_e_elec=best.get("e_dist_elec_J_per_m"), sim_e_mech=best.get("e_dist_mech_J_per_m"),
                       sim_from=f"run {best['run_id']}")
        else:
            row["sim_from"] = "no feasible run" if sweep.best is not None else "no selection stored"
        configs.append(row)
    for sim in (s for s in sources if s.kind == "simulation"):
        s = sim.summary
        row = {"label": "simulation", "source": sim.label, "kind": "simulation", "radius_m": s.get("radius_m"),
               "strategy": sim.strategy.upper(), **_settings(s.get("steer_deg"), s.get("wheel_rpm")),
               "sim_eps_m": s.get("eps_rms_m"), "sim_eps_rel_pct": _pct(s.get("eps_rms_rel")),
               "sim_e_elec": s.get("e_dist_elec_J_per_m"), "sim_e_mech": s.get("e_dist_mech_J_per_m"),
               "sim_from": f"simulate (status {s.get('status')})"}
        configs.append(row)
    optima = [c for c in configs if c["kind"] == "sweep optimum" and c.get("sim_e_elec") is not None]
    for ev in (s for s in sources if s.kind == "evaluation"):
        simulated = {d.get("group"): d for d in ev.summary.get("simulated") or [] if isinstance(d, dict)}
        for g in ev.groups.to_dict("records"):
            strategy = g.get("strategy") if isinstance(g.get("strategy"), str) else None
            row = {"label": f"trial group {g['group']}", "source": ev.label, "kind": "trial group",
                   "radius_m": g.get("radius_m"), "strategy": strategy.upper() if strategy else None,
                   "meas_n": int(g["n"]), "meas_eps_m": g.get("eps_rms_m_mean"), "meas_eps_m_std": g.get("eps_rms_m_std"),
                   "meas_eps_rel_pct": _pct(g.get("eps_rms_rel_mean")),
                   "meas_eps_rel_pct_std": _pct(g.get("eps_rms_rel_std")),
                   "meas_e_elec": g.get("e_dist_J_per_m_mean"), "meas_e_elec_std": g.get("e_dist_J_per_m_std")}
            sim = simulated.get(g["group"], {})
            # the simulated command is the group's own; without --simulate groups.csv gives it
            row.update(_settings(sim.get("steer_deg") or _stored(g, "steer_fl_deg", "steer_fr_deg"),
                                 sim.get("wheel_rpm") or _stored(g, "rpm_fl", "rpm_fr", "rpm_rl", "rpm_rr")))
            if finite(g.get("sim_e_dist_J_per_m")) is not None:
                row.update(sim_eps_m=g.get("sim_eps_rms_m"), sim_eps_rel_pct=_pct(g.get("sim_eps_rms_rel")),
                           sim_e_elec=g.get("sim_e_dist_J_per_m"), sim_e_mech=sim.get("e_dist_mech_J_per_m"),
                           sim_from="evaluate --simulate")
            else:  # beside the sweep optimum of the same radius and strategy, where there is one
                match = next((o for o in optima if row["strategy"] == o["strategy"] and finite(row["radius_m"])
                              and math.isclose(o["radius_m"], row["radius_m"], rel_tol=1e-9)), None)
                if match is not None:
                    row.update({k: match.get(k) for k in ("sim_eps_m", "sim_eps_rel_pct", "sim_e_elec", "sim_e_mech")})
                    row["sim_from"] = f"optimum of {match['source']} (same R and strategy)"
                else:
                    row["sim_from"] = "none"
            configs.append(row)
    return configs


def _stored(row, *keys):
    """The values of ``keys`` in a stored row, or None unless every one is a finite number."""
    values = [finite(row.get(k)) for k in keys]
    return None if any(v is None for v in values) else values


def _settings(steer, rpm):
    out = {}
    if steer:
        out.update(steer_fl_deg=steer[0], steer_fr_deg=steer[1])
    if rpm:
        out.update(dict(zip(("rpm_fl", "rpm_fr", "rpm_rl", "rpm_rr"), rpm)))
    return out


# --- the tables --------------------------------------------------------------------------------

_WHO = (Column("label", "configuration"), Column("source", "folder"), Column("radius_m", "R [m]", ".2f"),
        Column("strategy", "strategy"))


def settings_table(configs):
    cols = (*_WHO, Column("steer_fl_deg", "steering FL [deg]", ".1f"), Column("steer_fr_deg", "steering FR [deg]", ".1f"),
            Column("rpm_fl", "FL [RPM]", ".2f"), Column("rpm_fr", "FR [RPM]", ".2f"), Column("rpm_rl", "RL [RPM]", ".2f"),
            Column("rpm_rr", "RR [RPM]", ".2f"))
    return Table("settings", "Settings per configuration (the study's format)", cols, tuple(configs),
                 "Steering of the front wheels and the four wheel speeds; a sweep's speeds are its ratios times "
                 "its ref_rpm. n/a: not stored (no feasible run, or a single trial evaluated without its command).")


def tracking_table(configs):
    cols = (*_WHO, Column("sim_eps_m", "simulated ε_RMS [m]", ".5f"),
            Column("sim_eps_rel_pct", "simulated ε_RMS/R [%]", ".2f"), Column("sim_from", "simulated from"),
            Column("meas_eps_m", "measured ε_RMS [m]", ".5f", "meas_eps_m_std"),
            Column("meas_eps_rel_pct", "measured ε_RMS/R [%]", ".2f", "meas_eps_rel_pct_std"),
            Column("meas_n", "trials", "d"))
    return Table("tracking", "Tracking error", cols, tuple(configs),
                 "ε_RMS against the reference arc; measured values are the mean ± sample std over the repeats.")


def energy_table(configs):
    cols = (*_WHO, Column("sim_e_elec", "simulated E_dist elec [J/m]", ".1f"),
            Column("sim_e_mech", "simulated E_dist mech [J/m]", ".2f"), Column("sim_from", "simulated from"),
            Column("meas_e_elec", "measured E_dist elec [J/m]", ".1f", "meas_e_elec_std"), Column("meas_n", "trials", "d"))
    return Table("energy", "Energy per metre", cols, tuple(configs),
                 "Electrical and mechanical energy per metre travelled; measured: electrical, mean ± std.")


def savings_table(sources):
    rows = []
    for cmp in (s for s in sources if s.kind == "compare"):
        frame = cmp.comparison
        for radius in sorted(set(frame["radius_m"])):
            pair = frame[frame["radius_m"] == radius].set_index("strategy")
            if not {"fs", "ds"} <= set(pair.index):
                continue
            rows.append({"radius_m": float(radius), "basis": f"simulated optima ({pair.loc['fs', 'objective']})",
                         "source": cmp.label, "fs": f"r{float(radius):.12g}_fs", "ds": f"r{float(radius):.12g}_ds",
                         "e_fs": finite(pair.loc["fs", "e_dist_J_per_m"]), "e_ds": finite(pair.loc["ds", "e_dist_J_per_m"]),
                         "saving_pct": _pct(pair.loc["fs", "saving_rel"])})
    for ev in (s for s in sources if s.kind == "evaluation" and s.savings is not None):
        for r in ev.savings.to_dict("records"):
            rows.append({"radius_m": r["radius_m"], "basis": "measured (electrical)", "source": ev.label,
                         "fs": r["fs_group"], "ds": r["ds_group"], "e_fs": r["e_dist_fs_J_per_m"],
                         "e_ds": r["e_dist_ds_J_per_m"], "saving_pct": _pct(r["saving_rel"]),
                         "saving_pct_std": _pct(r.get("saving_rel_std"))})
    cols = (Column("radius_m", "R [m]", ".2f"), Column("basis", "basis"), Column("source", "folder"),
            Column("fs", "FS"), Column("ds", "DS"), Column("e_fs", "E_dist FS [J/m]", ".1f"),
            Column("e_ds", "E_dist DS [J/m]", ".1f"), Column("saving_pct", "FS saving [%]", ".1f", "saving_pct_std"))
    return Table("savings", "Saving of front steering over differential steering", cols, tuple(rows),
                 "(E_DS − E_FS)/E_DS as stored by compare (comparison.csv) and evaluate (savings.csv, ± from the "
                 "standard errors).")


def summary_table(sources):
    rows = []
    for s in sources:
        if s.kind == "compare":
            rows.append({"source": s.label, "kind": "compare", "notes": "; ".join(s.notes)})
            rows.extend(_sweep_summary(w, "sweep (in compare)") for w in s.sweeps)
        elif s.kind == "sweep":
            rows.append(_sweep_summary(s, "sweep"))
        elif s.kind == "simulation":
            m = s.summary
            rover = toml_table(s.rover_toml)
            medium = toml_table(m.get("medium_toml") if isinstance(m.get("medium_toml"), str) else None)
            rows.append({"source": s.label, "kind": "simulation", "rover": rover.get("name") or "not recorded",
                         "wheel": wheel_text(s.rover_toml) or
                         f"not recorded ({m.get('triangles_per_wheel')} triangles per wheel)",
                         "medium": medium.get("name") or m.get("medium"), "model": m.get("model"),
                         "seed": "none (deterministic)", "runs": 1,
                         "version": m.get("code_version") or "not recorded", "notes": "; ".join(s.notes)})
        elif s.kind == "evaluation":
            sim = (s.summary.get("simulated") or [{}])[0]
            rows.append({"source": s.label, "kind": "evaluation", "rover": "not recorded", "wheel": "not recorded",
                         "medium": sim.get("medium") or "no simulation", "model": sim.get("model") or "no simulation",
                         "seed": "none", "runs": len(s.trials), "version": "not recorded", "notes": "; ".join(s.notes)})
        elif s.kind == "calibration":
            rover = toml_table(s.rover_toml)
            rows.append({"source": s.label, "kind": "calibration", "rover": rover.get("name"),
                         "wheel": wheel_text(s.rover_toml), "medium": toml_table(s.medium_toml).get("name"),
                         "model": s.fit.get("model"), "seed": "none", "runs": len(s.fit.get("trials") or []),
                         "version": "not recorded", "notes": "; ".join(s.notes)})
        else:
            rows.append({"source": s.label, "kind": "unknown", "notes": "; ".join(s.notes)})
    cols = (Column("source", "folder"), Column("kind", "kind"), Column("rover", "rover"), Column("wheel", "wheel"),
            Column("medium", "medium"), Column("model", "model"), Column("seed", "seed"),
            Column("runs", "runs or trials"), Column("version", "code version"), Column("notes", "notes"))
    return Table("summary", "Run summary", cols, tuple(rows),
                 "What each input folder holds, as its manifest or summary records it.")


def _sweep_summary(s, kind):
    identity = s.identity
    return {"source": s.label, "kind": kind, "rover": toml_table(identity.get("rover_toml")).get("name"),
            "wheel": wheel_text(identity.get("rover_toml")), "medium": toml_table(identity.get("medium_toml")).get("name"),
            "model": identity.get("model"), "seed": identity.get("seed"), "runs": _runs(s),
            "version": s.manifest.get("sandsteer_version"), "notes": "; ".join(s.notes)}


def _runs(sweep):
    """The sweep's run count, as "stored of designed" while it has not finished."""
    total, done = sweep.manifest.get("runs", sweep.identity.get("samples")), len(sweep.results)
    return total if done == total else f"{done} of {total}"


def calibration_table(sources):
    rows = []
    for cal in (s for s in sources if s.kind == "calibration"):
        for fit in cal.fit.get("fits") or []:
            for name, p in (fit.get("parameters") or {}).items():
                rows.append({"source": cal.label, "fit": fit.get("kind"), "parameter": name, "start": p.get("start"),
                             "value": p.get("value"), "sigma": p.get("sigma")})
    cols = (Column("source", "folder"), Column("fit", "fit"), Column("parameter", "parameter"),
            Column("start", "start", ".6g"), Column("value", "fitted", ".6g", "sigma"))
    return Table("calibration", "Calibrated parameters", cols, tuple(rows), "Fitted value ± 1σ (fit.json).")


def build_tables(sources):
    """Every table of the report, in page order; empty ones left out (calibration) or kept so the
    page can say there is nothing to show."""
    configs = configurations(sources)
    tables = [summary_table(sources), settings_table(configs), tracking_table(configs), energy_table(configs),
              savings_table(sources)]
    cal = calibration_table(sources)
    if cal.rows:
        tables.append(cal)
    return tables
