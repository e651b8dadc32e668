"""``sandsteer report`` built from small real outputs: a compare folder, a sweep, the same sweep
selected with no feasible run, two simulations, an evaluation of synthetic trials made from those
simulations, and a folder of no known kind. The page must hold every table and figure, its
numbers must be the source files' numbers, and it must load in a real headless browser."""

import base64
import html
import json
import math
import os
import re
import shutil
import signal
import subprocess
import types
from html.parser import HTMLParser

import numpy as np
import pandas as pd
import pytest

from sandsteer.cli import main
from sandsteer.report.tables import md_escape
from sandsteer.rover.simulate import GROUPS
from sandsteer.sweep.store import config_hash
from tests.experiments.synthetic import pose_and_current, write_csv
from tests.unit.cli_checks import assert_one_line_error

FAST = ["--wheel", "smooth", "--duration", "2", "--workers", "1"]
TABLES = ("summary", "settings", "tracking", "energy", "savings")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    run = {k: root / k for k in ("study", "sweep", "nofeas", "g3", "g4", "eval", "junk", "report")}
    assert main(["optimize", "--radius", "0.6", "--samples", "8", *FAST, "--allow-incomplete",
                 "--out", str(run["sweep"])]) == 0
    shutil.copytree(run["sweep"], run["nofeas"])  # selected again requiring completion: 2 s runs never complete
    (run["nofeas"] / "best.json").unlink()  # else the failed selection keeps this good one
    # --no-figures: with no feasible run there is no optimum to simulate, and the report draws the
    # sweep's scatter from its results, never from the PNGs select writes (best.json and table.md
    # are the same bytes with or without them)
    assert main(["select", str(run["nofeas"]), "--no-figures"]) == 3
    assert main(["compare", "--radii", "0.6", "--samples", "4", *FAST, "--allow-incomplete", "--no-figures",
                 "--out", str(run["study"])]) == 0
    for group in ("G3", "G4"):
        assert main(["simulate", "--group", group, "--wheel", "smooth", "--duration", "2",
                     "--out", str(run[group.lower()])]) == 0
    logs = root / "logs"
    logs.mkdir()
    rng = np.random.default_rng(7)
    trials = []
    for group in ("G3", "G4"):  # two synthetic repeats of each simulation, as the loggers record them
        frame = pd.read_parquet(run[group.lower()] / "trajectory.parquet")
        result = types.SimpleNamespace(trajectory={c: frame[c].to_numpy() for c in frame.columns})
        radius, steer, rpm = GROUPS[group]
        for k in range(2):
            pose, current = pose_and_current(result, rng)
            write_csv(logs / f"{group}_{k}_pose.csv", pose)
            write_csv(logs / f"{group}_{k}_current.csv", current)
            trials.append(f'[[trial]]\ngroup = "{group}"\nradius_m = {radius}\nsteer_deg = {list(steer)}\n'
                          f'rpm = {list(rpm)}\npose = "{group}_{k}_pose.csv"\ncurrent = "{group}_{k}_current.csv"\n')
    (logs / "trials.toml").write_text("\n".join(trials), encoding="utf-8")
    (logs / "rover.toml").write_text('[wheel]\ntype = "smooth"\n', encoding="utf-8")
    assert main(["evaluate", "--trials", str(logs / "trials.toml"), "--simulate", "--rover", str(logs / "rover.toml"),
                 "--out", str(run["eval"])]) == 0
    run["junk"].mkdir()
    (run["junk"] / "notes.txt").write_text("not a sandsteer folder\n", encoding="utf-8")
    inputs = [str(run[k]) for k in ("study", "sweep", "nofeas", "g3", "g4", "eval", "junk")]
    assert main(["report", *inputs, "--out", str(run["report"])]) == 0
    page = (run["report"] / "index.html").read_text(encoding="utf-8")
    return {**run, "root": root, "page": page, "parsed": parse_page(page), "inputs": inputs}


# --- reading the page back with the standard library -------------------------------------------


class _Page(HTMLParser):
    """Tables (by data-table: rows of {column: (text, data-value, data-std)}), figures (by
    data-figure: the img src inside), notes, and every src/href."""

    def __init__(self):
        super().__init__()
        self.tables, self.figures, self.notes, self.links = {}, {}, [], []
        self._table = self._row = self._cell = self._figure = None
        self._note = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href"):
            if key in a:
                self.links.append(a[key])
        if tag == "table":
            self._table = self.tables.setdefault(a["data-table"], [])
        elif tag == "tr" and self._table is not None:
            self._row = {}
        elif tag == "td" and self._row is not None:
            self._cell = [a["data-col"], "", a.get("data-value"), a.get("data-std")]
        elif tag == "figure":
            self._figure = a["data-figure"]
            self.figures[self._figure] = None
        elif tag == "img" and self._figure is not None:
            self.figures[self._figure] = a["src"]
        elif tag == "p" and a.get("class") == "note":
            self._note = ""

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            col, text, value, std = self._cell
            self._row[col] = (text, None if value is None else float(value), None if std is None else float(std))
            self._cell = None
        elif tag == "tr" and self._row is not None:
            if self._row:
                self._table.append(self._row)
            self._row = None
        elif tag == "table":
            self._table = None
        elif tag == "figure":
            self._figure = None
        elif tag == "p" and self._note is not None:
            self.notes.append(self._note)
            self._note = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[1] += data
        if self._note is not None:
            self._note += data


def parse_page(page):
    parser = _Page()
    parser.feed(page)
    return parser


def row_of(parsed, table, folder, label=None):
    rows = [r for r in parsed.tables[table] if r["source"][0] == folder and (label is None or r["label"][0] == label)]
    assert len(rows) == 1, (table, folder, label, rows)
    return rows[0]


def check_cell(cell, stored, spec, scale=1.0, std=None):
    """The cell holds the stored number (times the column's unit scale) and shows it at the
    column's fixed precision."""
    text, value, shown_std = cell
    assert value == scale * stored
    expected = format(scale * stored, spec)
    if std is not None:
        assert shown_std == scale * std
        expected += " ± " + format(scale * std, spec)
    assert text == expected


# --- the page holds every table and figure, with the source files' numbers ---------------------


def test_page_holds_every_table_and_figure(built):
    parsed, page = built["parsed"], built["page"]
    assert set(TABLES) <= set(parsed.tables)
    figures = parsed.figures
    for name in (f"forces-{slug(built['g3'])}", f"forces-{slug(built['g4'])}", f"forces-{slug(built['sweep'])}-optimum",
                 "results", "wheel-1", f"scatter-{slug(built['sweep'])}", f"scatter-{slug(built['nofeas'])}"):
        assert name in figures, name
    forces = [k for k in figures if k.startswith("forces-")]
    assert len(forces) == 5  # g3, g4, the sweep's optimum, the two optima of the comparison (the no-feasible copy has none)
    scatters = [k for k in figures if k.startswith("scatter-")]
    assert len(scatters) == 4  # sweep, nofeas, study/r0.6_fs, study/r0.6_ds
    for key, src in figures.items():  # every figure drawn is embedded, the same bytes as its PNG file
        assert src.startswith("data:image/png;base64,"), key
        assert base64.b64decode(src.split(",", 1)[1]) == (built["report"] / "figures" / f"{key}.png").read_bytes()
    # nothing loaded from anywhere: no URL, and every link points inside the report folder
    assert "http://" not in page and "https://" not in page and "//" not in "".join(
        link for link in parsed.links if not link.startswith("data:"))
    for link in parsed.links:
        if not link.startswith("data:"):
            assert (built["report"] / link).is_file(), link
    # the run summary names rover, wheel, medium, model, seed and code version of the sweep
    summary = row_of(parsed, "summary", str(built["sweep"]))
    manifest = json.loads((built["sweep"] / "manifest.json").read_text())
    assert summary["seed"][0] == str(manifest["identity"]["seed"])
    assert summary["version"][0] == manifest["sandsteer_version"]
    assert summary["model"][0] == manifest["identity"]["model"] and summary["medium"][0] == "quartz_sand"
    assert summary["rover"][0] == "study_rover" and summary["wheel"][0].startswith("smooth (radius_m 0.06")


def test_settings_are_the_stored_optimum_in_the_studys_format(built):
    parsed = built["parsed"]
    best = json.loads((built["sweep"] / "best.json").read_text())
    ref_rpm = json.loads((built["sweep"] / "manifest.json").read_text())["identity"]["ref_rpm"]
    row = row_of(parsed, "settings", str(built["sweep"]))
    assert row["strategy"][0] == "FS"
    check_cell(row["radius_m"], best["radius_m"], ".2f")
    check_cell(row["steer_fl_deg"], best["steer_deg"][0], ".1f")
    check_cell(row["steer_fr_deg"], best["steer_deg"][1], ".1f")
    for wheel, rpm in zip(("fl", "fr", "rl", "rr"), best["rpm"]):
        check_cell(row[f"rpm_{wheel}"], rpm, ".2f")
    # the speeds are the ratios times the manifest's ref_rpm
    assert row["rpm_fl"][1] == ref_rpm
    assert [row[f"rpm_{w}"][1] for w in ("fr", "rl", "rr")] == pytest.approx(
        [ref_rpm * r for r in best["ratios"]], rel=1e-12)
    g4 = json.loads((built["g4"] / "summary.json").read_text())
    row = row_of(parsed, "settings", str(built["g4"]))
    assert row["strategy"][0] == "DS"
    for wheel, rpm in zip(("fl", "fr", "rl", "rr"), g4["wheel_rpm"]):
        check_cell(row[f"rpm_{wheel}"], rpm, ".2f")
    comparison = pd.read_csv(built["study"] / "comparison.csv").set_index("strategy")
    row = row_of(parsed, "settings", f"{built['study']}/r0.6_ds")
    check_cell(row["steer_fl_deg"], 0.0, ".1f")
    check_cell(row["rpm_rr"], comparison.loc["ds", "rpm_rr"], ".2f")


def test_tracking_and_energy_equal_the_source_files(built):
    parsed = built["parsed"]
    best = json.loads((built["sweep"] / "best.json").read_text())
    for folder, record in ((str(built["sweep"]), best),
                           (str(built["g3"]), json.loads((built["g3"] / "summary.json").read_text()))):
        row = row_of(parsed, "tracking", folder)
        check_cell(row["sim_eps_m"], record["eps_rms_m"], ".5f")
        check_cell(row["sim_eps_rel_pct"], record["eps_rms_rel"], ".2f", 100.0)
        row = row_of(parsed, "energy", folder)
        check_cell(row["sim_e_elec"], record["e_dist_elec_J_per_m"], ".1f")
        check_cell(row["sim_e_mech"], record["e_dist_mech_J_per_m"], ".2f")
    # measured beside simulated: the group means ± std and evaluate --simulate's values in one row
    groups = pd.read_csv(built["eval"] / "groups.csv").set_index("group")
    simulated = {d["group"]: d for d in json.loads((built["eval"] / "summary.json").read_text())["simulated"]}
    for group in ("G3", "G4"):
        g = groups.loc[group]
        row = row_of(parsed, "tracking", str(built["eval"]), f"trial group {group}")
        check_cell(row["meas_eps_m"], g["eps_rms_m_mean"], ".5f", std=g["eps_rms_m_std"])
        check_cell(row["meas_eps_rel_pct"], g["eps_rms_rel_mean"], ".2f", 100.0, std=g["eps_rms_rel_std"])
        check_cell(row["sim_eps_m"], g["sim_eps_rms_m"], ".5f")
        assert row["meas_n"][0] == "2"
        row = row_of(parsed, "energy", str(built["eval"]), f"trial group {group}")
        check_cell(row["meas_e_elec"], g["e_dist_J_per_m_mean"], ".1f", std=g["e_dist_J_per_m_std"])
        check_cell(row["sim_e_elec"], g["sim_e_dist_J_per_m"], ".1f")
        check_cell(row["sim_e_mech"], simulated[group]["e_dist_mech_J_per_m"], ".2f")
    # the savings: compare's (simulated optima) and evaluate's (measured, ± from the standard errors)
    comparison = pd.read_csv(built["study"] / "comparison.csv").set_index("strategy")
    row = row_of(parsed, "savings", str(built["study"]))
    check_cell(row["e_fs"], comparison.loc["fs", "e_dist_J_per_m"], ".1f")
    check_cell(row["e_ds"], comparison.loc["ds", "e_dist_J_per_m"], ".1f")
    check_cell(row["saving_pct"], comparison.loc["fs", "saving_rel"], ".1f", 100.0)
    savings = pd.read_csv(built["eval"] / "savings.csv").iloc[0]
    row = row_of(parsed, "savings", str(built["eval"]))
    assert (row["fs"][0], row["ds"][0]) == ("G3", "G4")
    check_cell(row["saving_pct"], savings["saving_rel"], ".1f", 100.0, std=savings["saving_rel_std"])


def test_unknown_folder_and_sweep_without_feasible_run_are_reported_in_place(built):
    parsed = built["parsed"]
    junk = row_of(parsed, "summary", str(built["junk"]))
    assert junk["kind"][0] == "unknown" and "not a folder that sandsteer" in junk["notes"][0]
    assert any(n.startswith(f"{built['junk']}: not a folder") for n in parsed.notes)
    row = row_of(parsed, "settings", str(built["nofeas"]))
    assert all(row[c][0] == "n/a" and row[c][1] is None for c in ("steer_fl_deg", "rpm_fr"))
    assert row_of(parsed, "tracking", str(built["nofeas"]))["sim_from"][0] == "no feasible run"
    # the selection's own one-line reason, beside the sweep's scatter
    assert any(n.startswith(f"{built['nofeas']}: no feasible run: none of 8 runs") for n in parsed.notes)
    assert parsed.figures[f"scatter-{slug(built['nofeas'])}"] is not None
    record = json.loads((built["report"] / "report.json").read_text())
    kinds = {s["path"]: s["kind"] for s in record["sources"]}
    assert kinds[str(built["junk"])] == "unknown" and kinds[str(built["study"])] == "compare"
    assert kinds[str(built["eval"])] == "evaluation" and kinds[str(built["g3"])] == "simulation"


def slug(path):
    return re.sub(r"[^A-Za-z0-9]+", "-", str(path)).strip("-").lower()


def test_tables_and_figures_are_also_files(built):
    parsed, out = built["parsed"], built["report"]
    for key in TABLES:
        frame = pd.read_csv(out / "tables" / f"{key}.csv")
        rows = parsed.tables[key]
        assert len(frame) == len(rows) > 0
        markdown = (out / "tables" / f"{key}.md").read_text(encoding="utf-8")
        for (_, csv_row), html_row in zip(frame.iterrows(), rows):
            for col, (text, value, std) in html_row.items():
                if value is not None:  # the CSV keeps the same number at full precision
                    assert csv_row[col] == pytest.approx(value, rel=1e-15, abs=0.0), (key, col)
                    spec = text_spec(text)
                    shown = format(int(csv_row[col]), "d") if spec == "d" else format(csv_row[col], spec)
                    assert text.split(" ± ")[0] == shown, (key, col)
                    if std is not None:
                        assert csv_row[f"{col}_std"] == pytest.approx(std, rel=1e-15, abs=0.0)
                assert f"| {md_escape(text)} |" in markdown  # as shown, markup characters escaped
    for key in parsed.figures:
        assert (out / "figures" / f"{key}.png").read_bytes().startswith(b"\x89PNG")
        assert "<svg" in (out / "figures" / f"{key}.svg").read_text(encoding="utf-8")[:2000]


def text_spec(text):
    """The fixed format a shown number was written with (its count of decimals)."""
    number = text.split(" ± ")[0]
    return f".{len(number.split('.')[1])}f" if "." in number else "d"


def test_bad_inputs_and_outputs(built, tmp_path, capsys):
    capsys.readouterr()
    out = tmp_path / "r"
    code = main(["report", str(built["sweep"]), str(tmp_path / "nowhere"), "--out", str(out)])
    captured = capsys.readouterr()
    assert_one_line_error(code, captured.out, captured.err)
    assert "nowhere: no such folder" in captured.err
    assert list(tmp_path.iterdir()) == []  # nothing written, no temporary left
    # an --out that holds something else is refused and left as it was
    other = tmp_path / "other"
    other.mkdir()
    (other / "keep.txt").write_text("mine\n")
    code = main(["report", str(built["g3"]), "--out", str(other)])
    captured = capsys.readouterr()
    assert_one_line_error(code, captured.out, captured.err)
    assert "not a sandsteer report" in captured.err and sorted(os.listdir(other)) == ["keep.txt"]
    # a report is replaced by the next one whole (here with fewer inputs)
    assert main(["report", str(built["g3"]), str(built["eval"]), "--out", str(out)]) == 0
    assert main(["report", str(built["g4"]), "--out", str(out)]) == 0
    sources = json.loads((out / "report.json").read_text())["sources"]
    assert [s["path"] for s in sources] == [str(built["g4"])]
    assert not (out / "figures" / f"forces-{slug(built['g3'])}.png").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other", "r"]  # no temporaries left beside


def test_a_wheel_mesh_file_that_is_gone_is_said_in_place(built, tmp_path):
    from sandsteer.report.figures import wheel_figures
    from sandsteer.report.sources import read_sources

    copy = tmp_path / "sweep"
    shutil.copytree(built["sweep"], copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    toml = manifest["identity"]["rover_toml"]
    wheel = toml[toml.index("[wheel]"):toml.index("[motor]")]
    manifest["identity"]["rover_toml"] = toml.replace(wheel, f'[wheel]\ntype = "file"\npath = "{tmp_path}/gone.stl"\n\n')
    manifest["config_hash"] = config_hash(manifest["identity"])
    (copy / "manifest.json").write_text(json.dumps(manifest))
    figures = wheel_figures(read_sources([str(copy), str(built["sweep"])]))
    assert [f.fig is None for f in figures] == [True, False]
    assert "gone.stl" in figures[0].note and figures[0].note.startswith("cannot be drawn")
    assert "3060 triangles" in figures[1].caption  # the smooth wheel the sweep simulated, from its manifest
    for f in figures:
        if f.fig is not None:
            import matplotlib.pyplot as plt

            plt.close(f.fig)


# --- the page in a real browser ------------------------------------------------------------------

CHECKER = """<script>
window.__errors = [];
window.addEventListener("error", function (e) {
  window.__errors.push(String(e.message || (e.target && (e.target.src || e.target.href)) || "error"));
}, true);
window.addEventListener("load", function () {
  var broken = [];
  for (var i = 0; i < document.images.length; i++) {
    var img = document.images[i];
    if (!img.complete || img.naturalWidth === 0) broken.push(i);
  }
  var out = document.createElement("pre");
  out.id = "verdict";
  out.textContent = JSON.stringify({images: document.images.length, broken: broken, errors: window.__errors});
  document.body.appendChild(out);
});
</script>"""


def chromium():
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        pytest.fail("chromium is not installed: the report's browser test needs it "
                    "(apt-get install chromium; .ci/run installs it)")
    return found


def run_browser(args, tmp_path, timeout_s=90):
    """chromium headless with ``args``; killed with its whole process group on timeout."""
    argv = [chromium(), "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
            f"--user-data-dir={tmp_path / 'profile'}", *args]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail(f"chromium did not finish within {timeout_s} s: {' '.join(argv)}")
    return proc.returncode, out.decode("utf-8", "replace"), err.decode("utf-8", "replace")


def verdict(page_path, tmp_path):
    page = page_path.read_text(encoding="utf-8")
    checked = page_path.with_name(f"checked-{page_path.name}")
    checked.write_text(page.replace("<head>", "<head>\n" + CHECKER, 1), encoding="utf-8")
    try:
        code, dom, err = run_browser(["--virtual-time-budget=5000", "--dump-dom", checked.as_uri()], tmp_path)
    finally:
        checked.unlink()
    found = re.search(r'<pre id="verdict">(.*?)</pre>', dom, re.DOTALL)
    assert code == 0 and found, f"no verdict in the page (exit {code}): {err[-500:]}"
    return json.loads(html.unescape(found.group(1)))


def test_the_page_loads_in_headless_chromium_without_missing_image_or_script_error(built, tmp_path):
    result = verdict(built["report"] / "index.html", tmp_path)
    assert result == {"images": len(built["parsed"].figures), "broken": [], "errors": []}
    # the checker sees what it should: a missing image and a script error in a page beside it
    bad = built["report"] / "bad.html"
    bad.write_text('<!DOCTYPE html><html><head></head><body><img src="figures/none.png">'
                   "<script>undefinedFunction();</script></body></html>", encoding="utf-8")
    try:
        seen = verdict(bad, tmp_path)
    finally:
        bad.unlink()
    assert seen["broken"] == [0] and len(seen["errors"]) == 2 and "undefinedFunction" in " ".join(seen["errors"])
    # a screenshot of the page is not blank
    from matplotlib.image import imread

    shot = tmp_path / "shot.png"
    code, _, err = run_browser([f"--screenshot={shot}", "--window-size=1280,2000",
                                (built["report"] / "index.html").as_uri()], tmp_path)
    assert code == 0 and shot.is_file(), err[-500:]
    pixels = imread(shot)[..., :3]
    assert pixels.shape[:2] == (2000, 1280)
    not_white = (pixels.min(axis=2) < 0.9).mean()
    assert 0.02 < not_white < 0.9 and pixels.std() > 0.05, (not_white, pixels.std())
    assert math.isfinite(pixels.std())


def test_a_group_evaluated_without_simulate_stands_beside_the_optimum_of_its_radius_and_strategy(built, tmp_path):
    from sandsteer.report.sources import read_sources
    from sandsteer.report.tables import configurations

    copy = tmp_path / "eval"
    shutil.copytree(built["eval"], copy)
    groups = pd.read_csv(copy / "groups.csv")
    groups.drop(columns=[c for c in groups.columns if c.startswith("sim_")]).to_csv(copy / "groups.csv", index=False)
    summary = json.loads((copy / "summary.json").read_text())
    (copy / "summary.json").write_text(json.dumps({**summary, "simulated": []}))
    configs = configurations(read_sources([str(built["sweep"]), str(copy)]))
    best = json.loads((built["sweep"] / "best.json").read_text())
    g3, g4 = (next(c for c in configs if c["label"] == f"trial group {g}") for g in ("G3", "G4"))
    assert g3["sim_from"] == f"optimum of {built['sweep']} (same R and strategy)"  # the FS sweep at 0.6 m
    assert (g3["sim_e_elec"], g3["sim_eps_m"]) == (best["e_dist_elec_J_per_m"], best["eps_rms_m"])
    assert g4["sim_from"] == "none" and "sim_e_elec" not in g4  # no DS sweep among the inputs
    assert g3["meas_e_elec"] == groups.set_index("group").loc["G3", "e_dist_J_per_m_mean"]


def test_a_compare_missing_a_sweep_and_an_edited_manifest_are_said_in_place(built, tmp_path):
    from sandsteer.report.sources import read_sources
    from sandsteer.report.tables import savings_table, summary_table

    study = tmp_path / "study"
    shutil.copytree(built["study"], study)
    shutil.rmtree(study / "r0.6_ds")
    edited = tmp_path / "edited"
    shutil.copytree(built["sweep"], edited)
    manifest = json.loads((edited / "manifest.json").read_text())
    manifest["identity"]["seed"] = 99  # its hash no longer matches
    (edited / "manifest.json").write_text(json.dumps(manifest))
    sources = read_sources([str(study), str(edited)])
    assert [s.kind for s in sources] == ["compare", "unknown"]
    assert [w.label for w in sources[0].sweeps] == [f"{study}/r0.6_fs"]
    missing = "r0.6_ds/ is missing: the R = 0.6 m DS sweep is not in the report beyond comparison.csv"
    assert sources[0].notes == (missing,)
    assert "cannot be read" in sources[1].notes[0] and "does not match its hash" in sources[1].notes[0]
    rows = {r["source"]: r for r in summary_table(sources).rows}
    assert "r0.6_ds/ is missing" in rows[str(study)]["notes"] and rows[str(edited)]["kind"] == "unknown"
    # the saving is compare's stored one all the same
    saving = pd.read_csv(study / "comparison.csv").set_index("strategy").loc["fs", "saving_rel"]
    assert savings_table(sources).rows[0]["saving_pct"] == 100.0 * saving


# --- what simulate records, and a hostile user's inputs ------------------------------------------


def close_all(figures):
    import matplotlib.pyplot as plt

    for group in figures.values():
        for f in group:
            if f.fig is not None:
                plt.close(f.fig)


def test_a_simulate_folder_names_its_rover_wheel_medium_model_and_version(built, tmp_path):
    from sandsteer.report.sources import read_sources
    from sandsteer.report.tables import summary_table

    stored = json.loads((built["g3"] / "summary.json").read_text())
    row = row_of(built["parsed"], "summary", str(built["g3"]))
    assert row["rover"][0] == "study_rover" and row["wheel"][0].startswith("smooth (radius_m 0.06")
    assert (row["medium"][0], row["model"][0]) == ("quartz_sand", stored["model"])
    assert row["version"][0] == stored["code_version"]
    # the wheel it simulated is drawn (the sweep's is the same smooth wheel: one render for both)
    wheel = re.search(r'<figure id="figure-wheel-1".*?</figure>', built["page"], re.DOTALL).group(0)
    assert html.escape(str(built["g3"])) in wheel.split("Used by", 1)[1]
    # a summary.json written before these were recorded still says so
    old = tmp_path / "old"
    shutil.copytree(built["g3"], old)
    (old / "summary.json").write_text(json.dumps({k: v for k, v in stored.items()
                                                  if k not in ("rover_toml", "medium_toml", "code_version")}))
    row = summary_table(read_sources([str(old)])).rows[0]
    assert row["rover"] == row["version"] == "not recorded" and row["wheel"].startswith("not recorded")


def test_nested_folders_given_together_are_shown_once(built):
    from sandsteer.report.figures import build_figures
    from sandsteer.report.sources import read_sources
    from sandsteer.report.tables import configurations

    fs = built["study"] / "r0.6_fs"
    sources = read_sources([str(fs / "optimum"), str(built["study"]), str(fs), str(built["sweep"] / "optimum"),
                            str(built["sweep"])])
    assert [s.kind for s in sources] == ["compare", "sweep"]
    assert sources[0].notes == (f"{fs / 'optimum'} was given too: it is part of this folder and shown once, here",
                                f"{fs} was given too: it is part of this folder and shown once, here")
    assert [c["source"] for c in configurations(sources)] == [f"{built['study']}/r0.6_fs", f"{built['study']}/r0.6_ds",
                                                              str(built["sweep"])]
    figures = build_figures(sources)
    try:
        assert len(figures["forces"]) == 3 and len(figures["sweeps"]) == 3
    finally:
        close_all(figures)


def test_names_that_share_a_slug_keep_their_own_figures_and_dollars_are_not_mathtext(built, tmp_path, capsys):
    names = ["run 1", "run-1", "cost $\\frac$ <b>&amp;\"q\"'|*"]
    for name in names:
        shutil.copytree(built["g3"], tmp_path / name)
    out = tmp_path / "out"
    assert main(["report", *(str(tmp_path / n) for n in names), "--out", str(out)]) == 0
    capsys.readouterr()
    record = json.loads((out / "report.json").read_text())
    forces = [k for k in record["figures"] if k.startswith("forces-")]
    assert len(forces) == len(set(forces)) == 3
    assert len({(out / "figures" / f"{k}.png").read_bytes() for k in forces}) == 3  # titles differ: none overwritten
    page = (out / "index.html").read_text(encoding="utf-8")
    parsed = parse_page(page)
    assert {r["source"][0] for r in parsed.tables["summary"]} == {str(tmp_path / n) for n in names}
    assert "<b>" not in page and html.escape(str(tmp_path / names[2])) in page
    markdown = (out / "tables" / "summary.md").read_text(encoding="utf-8")
    assert "cost $\\\\frac$ \\<b\\>\\&amp;\"q\"'\\|\\*" in markdown and "<b>" not in markdown


def partial_copy(built, tmp_path, keep):
    copy = tmp_path / f"partial{keep}"
    shutil.copytree(built["sweep"], copy)
    for part in sorted((copy / "results").glob("*.parquet"))[keep:]:
        part.unlink()
    return copy


def test_a_sweep_still_running_or_with_no_run_finished_says_so(built, tmp_path):
    from sandsteer.report.figures import scatter_figures
    from sandsteer.report.sources import read_sources
    from sandsteer.report.tables import summary_table

    part = partial_copy(built, tmp_path, 1)
    (part / "best.json").unlink()  # still running: not yet selected
    zero = partial_copy(built, tmp_path, 0)
    sources = read_sources([str(part), str(zero)])
    stored = len(sources[0].results)
    assert 0 < stored < 8
    assert sources[0].notes[0].startswith(f"{stored} of 8 runs stored: the sweep has not finished")
    assert sources[1].notes[0] == f"no run has finished (0 of 8); sandsteer optimize --out {zero} resumes"
    assert [r["runs"] for r in summary_table(sources).rows] == [f"{stored} of 8", "0 of 8"]
    figures = scatter_figures(sources)
    assert [f.note for f in figures] == ["no selection stored: no scatter", "no run has finished: no scatter"]


def test_a_scatter_of_thousands_of_runs_is_a_translucent_raster(built):
    from dataclasses import replace

    from sandsteer.report.figures import LARGE_SWEEP, scatter_figures
    from sandsteer.report.sources import read_sources

    sweep = read_sources([str(built["sweep"])])[0]
    many = pd.concat([sweep.results] * 1000, ignore_index=True).assign(run_id=np.arange(8 * 1000))
    (figure,) = scatter_figures([replace(sweep, results=many)])
    try:
        big = [c for c in figure.fig.axes[0].collections if len(c.get_offsets()) > LARGE_SWEEP]
        assert big and all(c.get_rasterized() and c.get_alpha() < 1 for c in big)
    finally:
        import matplotlib.pyplot as plt

        plt.close(figure.fig)


def test_an_out_that_is_holds_or_lies_in_an_input_or_holds_added_files_is_refused_untouched(built, tmp_path, capsys):
    g3 = tmp_path / "g3"
    shutil.copytree(built["g3"], g3)
    before = sorted(p.name for p in g3.iterdir())
    for out in (g3, g3 / "report", tmp_path):
        code = main(["report", str(g3), "--out", str(out)])
        captured = capsys.readouterr()
        assert_one_line_error(code, captured.out, captured.err)
        assert "input folder" in captured.err
    assert sorted(p.name for p in g3.iterdir()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g3"]
    # a report with a file of someone's added: replacing it would lose the file
    out = tmp_path / "report"
    assert main(["report", str(g3), "--out", str(out)]) == 0
    capsys.readouterr()
    (out / "figures" / "mine.txt").write_text("mine\n")
    code = main(["report", str(g3), "--out", str(out)])
    captured = capsys.readouterr()
    assert_one_line_error(code, captured.out, captured.err)
    assert "files it did not write (figures/mine.txt)" in captured.err
    assert (out / "figures" / "mine.txt").read_text() == "mine\n"


def test_an_interrupted_report_leaves_the_previous_one_whole(built, tmp_path, monkeypatch, capsys):
    from sandsteer.report import page

    out = tmp_path / "report"
    assert main(["report", str(built["g3"]), "--out", str(out)]) == 0
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*"))
    real = page._write

    def interrupted(folder, *args):
        real(folder, *args)  # everything written, then Ctrl-C before the swap
        raise KeyboardInterrupt

    monkeypatch.setattr(page, "_write", interrupted)
    assert main(["report", str(built["g4"]), "--out", str(out)]) == 130
    capsys.readouterr()
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == files
    assert [s["path"] for s in json.loads((out / "report.json").read_text())["sources"]] == [str(built["g3"])]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_svg_files_name_no_url_but_their_namespaces_and_dtd(built):
    allowed = {"http://www.w3.org/2000/svg", "http://www.w3.org/1999/xlink",
               "http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd"}
    for svg in (built["report"] / "figures").glob("*.svg"):
        urls = set(re.findall(r"https?://[^\"'\s<>)]+", svg.read_text(encoding="utf-8")))
        assert urls <= allowed, (svg.name, urls - allowed)


def test_tables_fit_an_a4_page_width_even_with_long_folder_names(built, tmp_path):
    long = tmp_path / ("a_folder_name_without_any_space_to_break_at_" * 2) / "study"
    shutil.copytree(built["study"], long)
    out = tmp_path / "report"
    assert main(["report", str(long), str(built["g3"]), "--out", str(out)]) == 0
    measure = """<script>window.addEventListener("load", function () {
      var pre = document.createElement("pre"); pre.id = "verdict"; var t = document.querySelectorAll("table");
      var widths = []; for (var i = 0; i < t.length; i++) widths.push(t[i].getBoundingClientRect().width);
      pre.textContent = JSON.stringify({body: document.body.clientWidth, tables: widths});
      document.body.appendChild(pre); });</script>"""
    page = out / "m.html"
    page.write_text((out / "index.html").read_text(encoding="utf-8").replace("<head>", "<head>" + measure, 1))
    code, dom, err = run_browser(["--window-size=794,1123", "--virtual-time-budget=5000", "--dump-dom",
                                  page.as_uri()], tmp_path)
    found = re.search(r'<pre id="verdict">(.*?)</pre>', dom, re.DOTALL)
    assert code == 0 and found, err[-500:]
    seen = json.loads(html.unescape(found.group(1)))
    assert len(seen["tables"]) == 5 and max(seen["tables"]) <= seen["body"] + 1, seen
    assert "@media print" in (out / "index.html").read_text(encoding="utf-8")


def test_the_wheel_picture_keeps_its_long_title_inside_the_figure():
    """A spiral wheel's title names every parameter: wrapped, it stays inside the picture."""
    from types import SimpleNamespace

    from sandsteer.geometry.wheels import SpiralWheel
    from sandsteer.report.figures import wheel_figures
    from sandsteer.rover.spec import RoverSpec

    toml = RoverSpec(wheel=SpiralWheel(segment_mm=4.0, slices=4)).to_toml()
    (figure,) = wheel_figures([SimpleNamespace(kind="simulation", label="run", rover_toml=toml)])
    fig = figure.fig
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        title = fig.axes[0].title
        assert "side_factor 8" in title.get_text() and "triangles" in title.get_text()
        e, box = title.get_window_extent(renderer), fig.bbox
        assert box.x0 <= e.x0 and e.x1 <= box.x1 and box.y0 <= e.y0 and e.y1 <= box.y1
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)


def test_a_trial_group_evaluated_without_simulate_shows_the_settings_of_its_trials_file(tmp_path, capsys):
    """The trials file gives every trial's steering and wheel speeds: groups.csv keeps them per
    group, and the report's settings table shows them (it showed n/a without --simulate)."""
    from tests.experiments.test_experiments import arc_logs

    pose, current, _ = arc_logs(tmp_path)
    (tmp_path / "trials.toml").write_text(
        f'[[trial]]\ngroup = "G3"\nradius_m = 0.6\nsteer_deg = [7.0, 12.0]\nrpm = [6.0, 7.2, 4.8, 7.2]\n'
        f'pose = "{pose.name}"\ncurrent = "{current.name}"\n', encoding="utf-8")
    assert main(["evaluate", "--trials", str(tmp_path / "trials.toml"), "--out", str(tmp_path / "eval")]) == 0
    groups = pd.read_csv(tmp_path / "eval" / "groups.csv")
    settings = ["steer_fl_deg", "steer_fr_deg", "rpm_fl", "rpm_fr", "rpm_rl", "rpm_rr"]
    assert groups.loc[0, settings].tolist() == [7.0, 12.0, 6.0, 7.2, 4.8, 7.2]
    assert main(["report", str(tmp_path / "eval"), "--out", str(tmp_path / "report")]) == 0
    capsys.readouterr()
    table = pd.read_csv(tmp_path / "report" / "tables" / "settings.csv")
    (row,) = table.to_dict("records")
    assert [row[c] for c in table.columns[-6:]] == [7.0, 12.0, 6.0, 7.2, 4.8, 7.2]


def test_a_full_disk_is_one_line_exit_1_and_writes_no_report(tmp_path, capsys, monkeypatch):
    import errno

    import matplotlib.figure

    run = tmp_path / "g3"
    assert main(["simulate", "--group", "G3", "--wheel", "smooth", "--duration", "1", "--out", str(run)]) == 0
    capsys.readouterr()

    def full_disk(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full_disk)
    code = main(["report", str(run), "--out", str(tmp_path / "report")])
    out, err = capsys.readouterr()
    assert code == 1 and out == "" and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith(f"sandsteer: error: no space left on the device to write {tmp_path / 'report'} ("), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g3"]  # no report, no temporary folder


def test_one_wheel_recorded_by_a_sweep_and_by_a_simulation_is_one_wheel_in_the_report():
    """A sweep's manifest leaves out wheel keys added since records began where they hold the
    value every wheel had before (steep_factor 0.5); a run summary writes them. The report reads
    both as the one wheel they are: one figure used by both, one text in the tables."""
    from types import SimpleNamespace

    from sandsteer.geometry.wheels import SpiralWheel
    from sandsteer.report.figures import wheel_figures
    from sandsteer.report.sources import wheel_text
    from sandsteer.rover.spec import RoverSpec

    rover = RoverSpec(wheel=SpiralWheel(segment_mm=4.0, slices=4, steep_factor=0.5))
    manifest_toml, summary_toml = rover.to_toml(recorded=True), rover.to_toml()
    assert "steep_factor" not in manifest_toml and "steep_factor = 0.5" in summary_toml
    assert wheel_text(manifest_toml) == wheel_text(summary_toml)
    sources = [SimpleNamespace(kind="sweep", label="sweep", identity={"rover_toml": manifest_toml}),
               SimpleNamespace(kind="simulation", label="run", rover_toml=summary_toml)]
    import matplotlib.pyplot as plt

    try:
        (figure,) = wheel_figures(sources)
        assert "sweep, run" in figure.caption
        # another steep factor is another wheel
        other = RoverSpec(wheel=SpiralWheel(segment_mm=4.0, slices=4, steep_factor=0.7)).to_toml()
        assert len(wheel_figures(sources + [SimpleNamespace(kind="simulation", label="b", rover_toml=other)])) == 2
    finally:
        plt.close("all")
