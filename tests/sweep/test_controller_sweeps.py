"""Sweeps with the arc controller on (issue 16 part 2) and ``sandsteer robustness`` (part 4):
the controller reaches every run and the manifest, an open-loop sweep keeps the identity it
had before the controller existed, runs with feedback are the same bits in one worker and in
two, and robustness re-simulates each optimum on scaled sand, refusing bad input in one line."""

import json

import pandas as pd
import pytest

from sandsteer.cli import main
from tests.unit.cli_checks import assert_one_line_error

SMALL = ["--radius", "0.6", "--samples", "4", "--wheel", "smooth", "--duration", "2", "--allow-incomplete",
         "--no-figures", "--eps-acc-rel", "0.5"]


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    base = tmp_path_factory.mktemp("ctl")
    made = {}
    for name, flags in (("open", ["--workers", "1"]), ("arc1", ["--controller", "arc", "--workers", "1"]),
                        ("arc2", ["--controller", "arc", "--workers", "2"])):
        made[name] = base / name
        assert main(["optimize", *SMALL, *flags, "--out", str(made[name])]) == 0
    return made


def test_the_controller_reaches_the_runs_and_the_identity_and_open_loop_keeps_its_identity(sweeps):
    from sandsteer.rover.simulate import simulate
    from sandsteer.sweep.config import SweepConfig
    from sandsteer.sweep.space import PARAMETERS
    from sandsteer.sweep.store import read_manifest

    open_id = read_manifest(sweeps["open"])["identity"]
    arc_id = read_manifest(sweeps["arc1"])["identity"]
    assert "controller" not in open_id and "[controller]" not in open_id["rover_toml"]
    assert arc_id["controller"] == "arc" and "[controller]" in arc_id["rover_toml"]
    config = SweepConfig.from_manifest(read_manifest(sweeps["arc1"]))
    assert config.controller == "arc" and config.settings().controller == "arc"
    rows = pd.read_parquet(sweeps["arc1"] / "results").sort_values("run_id")
    row = rows.iloc[2]
    s = simulate(config.rover, config.medium, config.command(row[list(PARAMETERS)].to_numpy(float)),
                 config.task(), config.settings()).summary
    assert s["eps_rms_m"] == row["eps_rms_m"] and s["e_dist_elec_J_per_m"] == row["e_dist_elec_J_per_m"]
    opened = pd.read_parquet(sweeps["open"] / "results").sort_values("run_id")
    assert not (opened["eps_rms_m"].to_numpy() == rows["eps_rms_m"].to_numpy()).all()


def test_runs_with_feedback_are_the_same_bits_in_one_worker_and_in_two(sweeps):
    one = pd.read_parquet(sweeps["arc1"] / "results").sort_values("run_id").reset_index(drop=True)
    two = pd.read_parquet(sweeps["arc2"] / "results").sort_values("run_id").reset_index(drop=True)
    for column in ("eps_rms_m", "e_dist_elec_J_per_m", "energy_mech_J", "steps"):
        assert (one[column].to_numpy() == two[column].to_numpy()).all()


def test_robustness_resimulates_each_optimum_on_each_plant_scale(sweeps, tmp_path, capsys):
    out = tmp_path / "robust"
    code = main(["robustness", str(sweeps["open"]), str(sweeps["arc1"]), "--plant-scale", "0.8", "1.0",
                 "--out", str(out), "--json"])
    printed, err = capsys.readouterr()
    assert code == 0, err
    data = json.loads(printed)
    table = pd.read_csv(out / "robustness.csv")
    assert len(table) == 4 and list(table["plant_scale"]) == [0.8, 1.0, 0.8, 1.0]
    assert list(table["controller"]) == ["none", "none", "arc", "arc"]
    assert (out / "robustness.png").read_bytes().startswith(b"\x89PNG")
    assert "| plant scale |" in (out / "robustness.md").read_text()
    # at scale 1 the plant is the model: the optimum's own sweep row, bit for bit
    for name, rows in (("open", data["rows"][:2]), ("arc1", data["rows"][2:])):
        best = json.loads((sweeps[name] / "best.json").read_text())
        assert rows[1]["eps_rms_m"] == best["eps_rms_m"]
        assert rows[0]["eps_rms_m"] != rows[1]["eps_rms_m"]  # softer sand is another run


@pytest.mark.parametrize("argv, match", [
    (["robustness", "NOWHERE", "--out", "OUT"], "no such sweep folder"),
    (["robustness", "EMPTY", "--out", "OUT"], "not a sweep folder"),
    (["robustness", "OPEN", "--plant-scale", "0", "--out", "OUT"], "must be positive"),
    (["robustness", "OPEN", "--plant-scale", "--out", "OUT"], "--plant-scale"),
    (["simulate", "--controller", "pid"], "invalid choice"),
    (["simulate", "--controller", "arc", "--dt", "0.003", "--duration", "1"], "not a whole number of 3 ms time steps"),
    (["simulate", "--plant-scale", "-1"], "must be positive"),
    (["optimize", "--radius", "0.6", "--controller", "arc", "--dt", "0.003", "--out", "OUT"],
     "not a whole number of 3 ms time steps"),
])
def test_bad_input_is_one_line_exit_2(sweeps, tmp_path, capsys, argv, match):
    (tmp_path / "EMPTY").mkdir()
    names = {"NOWHERE": tmp_path / "nowhere", "EMPTY": tmp_path / "EMPTY", "OPEN": sweeps["open"],
             "OUT": tmp_path / "out"}
    code = main([str(names.get(a, a)) for a in argv])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert match in err
    assert not (tmp_path / "out").exists()


def test_a_rover_file_controller_table_is_read_checked_and_printed(tmp_path, capsys):
    path = tmp_path / "rover.toml"
    path.write_text("[controller]\nk_yaw_per_s = 3.5\nrate_hz = 100.0\n", encoding="utf-8")
    assert main(["simulate", "--rover", str(path), "--print-rover"]) == 0
    out = capsys.readouterr().out
    assert "[controller]" in out and "k_yaw_per_s = 3.5" in out and "rate_hz = 100.0" in out
    path.write_text("[controller]\nk_yawn = 3.5\n", encoding="utf-8")
    code = main(["simulate", "--rover", str(path), "--print-rover"])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "[controller]: unknown key(s) k_yawn" in err


def test_the_saving_of_fs_over_ds_pairs_strategies_of_one_radius_controller_and_scale():
    from sandsteer.optimize.robustness import fs_over_ds_savings, robustness_markdown

    def row(strategy, controller, scale, e):
        return {"sweep": f"/x/{strategy}{controller}", "radius_m": 0.6, "strategy": strategy, "controller": controller,
                "plant_scale": scale, "status": "ok", "completed": True, "eps_rms_rel": 0.01,
                "e_dist_elec_J_per_m": e, "energy_servo_J": 0.0}

    rows = [row("fs", "arc", 1.0, 150.0), row("ds", "arc", 1.0, 200.0), row("fs", "none", 1.0, 180.0),
            row("fs", "arc", 0.7, 160.0), row("ds", "arc", 0.7, None)]
    savings = fs_over_ds_savings(rows)
    assert [(s["controller"], s["plant_scale"]) for s in savings] == [("arc", 0.7), ("arc", 1.0)]
    assert savings[0]["saving"] is None and savings[1]["saving"] == pytest.approx(0.25)
    text = robustness_markdown(rows, savings)
    assert "| 0.6 | arc | 1 | 25.0 |" in text and "| 0.6 | arc | 0.7 | n/a |" in text


def test_robustness_lists_a_folder_without_an_optimum_and_computes_the_rest(sweeps, tmp_path, capsys):
    import shutil

    from sandsteer.optimize.robustness import robustness_figure
    from sandsteer.sweep.options import sweep_config
    from sandsteer.sweep.store import SweepStore

    # a DS sweep of the same radius and controller as arc1 whose runs never finished (never selected)
    unselected = tmp_path / "ds_unselected"
    config = sweep_config({"radius": 0.6, "strategy": "ds", "controller": "arc", "samples": 2, "wheel": "smooth",
                           "duration": 2})
    SweepStore.create_or_resume(unselected, config.identity(), config.design())
    # the open-loop sweep selected at a threshold no run meets
    infeasible = tmp_path / "open_infeasible"
    shutil.copytree(sweeps["open"], infeasible)
    (infeasible / "best.json").unlink()
    shutil.rmtree(infeasible / "optimum")
    assert main(["select", str(infeasible), "--eps-acc", "1e-9", "--no-figures"]) == 3
    capsys.readouterr()
    out = tmp_path / "robust"
    code = main(["robustness", str(sweeps["arc1"]), str(unselected), str(infeasible), "--plant-scale", "1.0",
                 "--out", str(out), "--json"])
    printed, err = capsys.readouterr()
    assert code == 0
    assert len(err.splitlines()) == 1
    assert f"no optimum in {unselected} (never selected), {infeasible} (no feasible run)" in err
    data = json.loads(printed)
    best = json.loads((sweeps["arc1"] / "best.json").read_text())
    assert data["rows"][0]["eps_rms_m"] == best["eps_rms_m"]  # the rest is still computed
    table = pd.read_csv(out / "robustness.csv")
    assert list(table["status"])[1:] == ["no optimum", "no optimum"] and table.loc[0, "status"] != "no optimum"
    assert table.loc[1:, ["run_id", "eps_rms_m", "e_dist_elec_J_per_m"]].isna().all().all()
    # the pair (R 0.6, arc, scale 1) has no DS optimum: no saving
    assert data["fs_over_ds_savings"] == [{"radius_m": 0.6, "controller": "arc", "plant_scale": 1.0, "saving": None,
                                           "note": "no DS optimum"}]
    text = (out / "robustness.md").read_text()
    assert "| 1 | no optimum | n/a | n/a | n/a |" in text and "| 0.6 | arc | 1 | n/a (no DS optimum) |" in text
    assert (out / "robustness.png").read_bytes().startswith(b"\x89PNG")
    legend = [t.get_text() for t in robustness_figure(data["rows"]).axes[1].get_legend().get_texts()]
    assert len(legend) == 3 and sum(t.endswith(": no optimum") for t in legend) == 2
    # --out a file: that one line, not also the list of folders without an optimum
    afile = tmp_path / "afile"
    afile.write_text("x")
    code = main(["robustness", str(sweeps["arc1"]), str(unselected), "--out", str(afile)])
    printed, err = capsys.readouterr()
    assert code == 2 and err.splitlines() == [f"sandsteer: error: robustness: --out {afile}: is a file, not a folder"]
    # a best.json that cannot be read is refused, not taken for a sweep never selected
    (infeasible / "best.json").write_text("{not json")
    code = main(["robustness", str(sweeps["arc1"]), str(infeasible), "--out", str(tmp_path / "r2")])
    printed, err = capsys.readouterr()
    assert code == 2 and len(err.splitlines()) == 1 and f"{infeasible / 'best.json'}: unreadable" in err
    assert not (tmp_path / "r2").exists()
    # no optimum anywhere: the table is still written, and the exit status says nothing was driven
    assert main(["robustness", str(unselected), "--out", str(tmp_path / "none")]) == 3
    assert "no optimum" in capsys.readouterr().err
    assert len(pd.read_csv(tmp_path / "none" / "robustness.csv")) == 3
