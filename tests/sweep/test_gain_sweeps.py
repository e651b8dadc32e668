"""Sweeping the arc controller's gains with the steering parameters (issue 16 part 2,
``--range gain_NAME LO HI``): each swept gain is one more dimension of the Sobol design, every
run stores the gains it ran with, the optimum is simulated again with its own gains, the
identity changes only where gains are swept, and bad gain ranges are one line, exit 2."""

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sandsteer.cli import main
from sandsteer.errors import InputError
from sandsteer.sweep.config import SweepConfig
from sandsteer.sweep.options import sweep_config
from sandsteer.sweep.space import GAINS, PARAMETERS, TABLE_I, ParameterSpace, sobol_design
from sandsteer.sweep.store import config_hash, first_difference, read_manifest
from tests.unit.cli_checks import assert_one_line_error

SMALL = ["--radius", "0.6", "--wheel", "smooth", "--duration", "2", "--allow-incomplete", "--no-figures",
         "--eps-acc-rel", "0.5", "--workers", "1", "--controller", "arc"]
GAIN_RANGES = ["--range", "gain_k_yaw_per_s", "2", "30", "--range", "gain_k_cross_per_s", "0.2", "4"]


def test_each_swept_gain_is_a_design_dimension_spanning_its_range_and_drawn_anew_each_run():
    space = ParameterSpace(gains={"k_yaw_per_s": (2.0, 30.0), "k_heading": (0.5, 1.5)})
    design = sobol_design(space, 64, seed=0)
    # GAINS order, whatever order the ranges were given in
    assert list(design.columns) == ["run_id", *PARAMETERS, "gain_k_heading", "gain_k_yaw_per_s"]
    assert space.dimensions == (*PARAMETERS, "gain_k_heading", "gain_k_yaw_per_s")
    for column, (lo, hi) in (("gain_k_yaw_per_s", (2.0, 30.0)), ("gain_k_heading", (0.5, 1.5))):
        values = design[column].to_numpy()
        assert values.min() >= lo and values.max() <= hi
        # 64 Sobol points leave no gap wider than a few 64ths of the range at either end
        assert values.min() - lo < 0.05 * (hi - lo) and hi - values.max() < 0.05 * (hi - lo)
        assert len(np.unique(values)) == 64
    # the gains are their own axes, not a copy of a parameter's
    assert abs(np.corrcoef(design["gain_k_yaw_per_s"], design["ratio_fr"])[0, 1]) < 0.3
    values = design[list(space.columns)].to_numpy()
    assert np.allclose(space.scale(space.unit(values)), values, rtol=0, atol=1e-12)
    # ds: the three ratios and the gains are drawn
    ds = ParameterSpace("ds", gains={"k_heading": (0.5, 1.5)})
    assert ds.dimensions == ("ratio_fr", "ratio_rl", "ratio_rr", "gain_k_heading")
    assert (sobol_design(ds, 8)[["steer_fl_deg", "steer_fr_deg"]].to_numpy() == 0.0).all()


def test_the_identity_changes_with_gain_ranges_and_not_without():
    plain = sweep_config({"radius": 0.6, "controller": "arc", "samples": 8})
    # the space as every identity made before gains could be swept wrote it: no "gains" key
    assert plain.identity()["space"] == {"strategy": "fs", "ranges": {k: list(v) for k, v in TABLE_I.items()},
                                         "allow_out_of_range": False}
    assert plain.design().columns.tolist() == ["run_id", *PARAMETERS]
    assert plain.space.gains == {} and plain.rover_for(plain.design().iloc[0, 1:].to_numpy()) is plain.rover
    swept = sweep_config({"radius": 0.6, "controller": "arc", "samples": 8, "ranges": {"gain_k_yaw_per_s": (2, 30)}})
    assert first_difference(plain.identity(), swept.identity()) == "space.gains"
    assert swept.identity()["space"]["gains"] == {"k_yaw_per_s": [2.0, 30.0]}
    assert config_hash(plain.identity()) != config_hash(swept.identity())
    other = sweep_config({"radius": 0.6, "controller": "arc", "samples": 8, "ranges": {"gain_k_yaw_per_s": (2, 31)}})
    assert config_hash(other.identity()) != config_hash(swept.identity())
    for config in (plain, swept):  # a folder's manifest rebuilds the same sweep, hash and all
        back = SweepConfig.from_identity(config.identity())
        assert back.space == config.space and config_hash(back.identity()) == config_hash(config.identity())
    # a resumed sweep keeps the gains it swept, as it keeps its ranges
    assert sweep_config({}, base=swept).space.gains == {"k_yaw_per_s": (2.0, 30.0)}


@pytest.fixture(scope="module")
def gain_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("gains") / "s"
    assert main(["optimize", *SMALL, *GAIN_RANGES, "--samples", "3", "--out", str(out)]) == 0
    return out


def _rover_with(config, row):
    """The rover of a results row, built by hand from its gain columns (not through rover_for)."""
    gains = dataclasses.replace(config.rover.controller, k_yaw_per_s=float(row["gain_k_yaw_per_s"]),
                                k_cross_per_s=float(row["gain_k_cross_per_s"]))
    return dataclasses.replace(config.rover, controller=gains)


def test_every_run_stores_the_gains_it_ran_with(gain_sweep):
    from sandsteer.rover.simulate import simulate

    config = SweepConfig.from_manifest(read_manifest(gain_sweep))
    rows = pd.read_parquet(gain_sweep / "results").sort_values("run_id").reset_index(drop=True)
    design = pd.read_parquet(gain_sweep / "design.parquet")
    for column, (lo, hi) in (("gain_k_yaw_per_s", (2.0, 30.0)), ("gain_k_cross_per_s", (0.2, 4.0))):
        assert (rows[column].to_numpy() == design[column].to_numpy()).all()
        assert ((rows[column] >= lo) & (rows[column] <= hi)).all() and rows[column].nunique() == len(rows)
    row = rows.iloc[2]
    command = config.command(row[list(PARAMETERS)].to_numpy(float))
    s = simulate(_rover_with(config, row), config.medium, command, config.task(), config.settings()).summary
    for key in ("eps_rms_m", "e_dist_elec_J_per_m", "energy_mech_J", "steps"):
        assert s[key] == row[key]
    # and the gains decided the run: the rover's own gains drive another one
    base = simulate(config.rover, config.medium, command, config.task(), config.settings()).summary
    assert base["eps_rms_m"] != row["eps_rms_m"]


def test_a_failed_run_of_a_gain_sweep_keeps_its_gains_and_a_short_row_is_refused():
    """A run that could not be done is stored with every drawn value, gains included; a caller
    handing the five steering parameters for a gain sweep's columns is a bug, not a short row."""
    from sandsteer.sweep.context import failed_row

    columns = (*PARAMETERS, "gain_k_yaw_per_s")
    row = failed_row(7, (1.0, 2.0, 3.0, 4.0, 5.0, 9.5), "it broke", columns)
    assert row["gain_k_yaw_per_s"] == 9.5 and row["status"] == "failed: it broke" and not row["completed"]
    with pytest.raises(ValueError, match="5 parameters for the 6 columns"):
        failed_row(7, (1.0, 2.0, 3.0, 4.0, 5.0), "it broke", columns)


def test_a_refined_point_of_a_gain_sweep_names_its_gains_as_best_json_does():
    from sandsteer.optimize.refine import _point

    swept = sweep_config({"radius": 0.6, "controller": "arc", "samples": 8, "ranges": {"gain_k_yaw_per_s": (2, 30)}})
    row = {**swept.design().iloc[3].to_dict(), "eps_rms_m": 0.01, "eps_rms_rel": 0.01 / 0.6,
           "e_dist_elec_J_per_m": 200.0, "completed": True}
    point = _point(row, swept, "e_dist_elec_J_per_m")
    assert point["gains"] == {"k_yaw_per_s": row["gain_k_yaw_per_s"]}
    plain = sweep_config({"radius": 0.6, "controller": "arc", "samples": 8})
    assert "gains" not in _point({**row, "run_id": 3}, plain, "e_dist_elec_J_per_m")


def test_the_optimum_is_simulated_again_with_its_own_gains(gain_sweep, tmp_path, capsys):
    best = json.loads((gain_sweep / "best.json").read_text())
    rows = pd.read_parquet(gain_sweep / "results").set_index("run_id")
    row = rows.loc[best["run_id"]]
    assert best["gains"] == {"k_cross_per_s": row["gain_k_cross_per_s"], "k_yaw_per_s": row["gain_k_yaw_per_s"]}
    summary = json.loads((gain_sweep / "optimum" / "summary.json").read_text())
    assert summary["gains"] == best["gains"]
    assert summary["eps_rms_m"] == best["eps_rms_m"] and summary["e_dist_elec_J_per_m"] == best["e_dist_elec_J_per_m"]
    assert "swept [controller] gains of the optimum: k_cross_per_s" in (gain_sweep / "table.md").read_text()
    # robustness drives the optimum with its gains: on the model's sand, its sweep row bit for bit
    out = tmp_path / "robust"
    assert main(["robustness", str(gain_sweep), "--plant-scale", "1.0", "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["rows"][0]["eps_rms_m"] == best["eps_rms_m"]
    table = pd.read_csv(out / "robustness.csv")
    assert table.loc[0, "gain_k_yaw_per_s"] == best["gains"]["k_yaw_per_s"]
    assert "k_yaw_per_s" in (out / "robustness.md").read_text()


def test_a_gain_sweep_grows_and_resumes_with_its_gains(gain_sweep, tmp_path, capsys):
    # grown in a copy: the module's sweep stays the 3-run sweep the other tests read
    gain_sweep = Path(shutil.copytree(gain_sweep, tmp_path / "grown"))
    manifest = read_manifest(gain_sweep)
    before = pd.read_parquet(gain_sweep / "results").sort_values("run_id").reset_index(drop=True)
    # grown without repeating the ranges: the folder's own gains and hash are kept
    assert main(["optimize", "--out", str(gain_sweep), "--samples", "4", "--eps-acc-rel", "0.5", "--no-figures",
                 "--allow-incomplete", "--workers", "1"]) == 0
    after = read_manifest(gain_sweep)
    assert after["config_hash"] == manifest["config_hash"] and after["runs"] == 4
    grown = pd.read_parquet(gain_sweep / "results").sort_values("run_id").reset_index(drop=True)
    pd.testing.assert_frame_equal(grown.head(3), before)
    config = SweepConfig.from_manifest(after)
    assert (grown["gain_k_yaw_per_s"].to_numpy() == config.design()["gain_k_yaw_per_s"].to_numpy()).all()
    capsys.readouterr()
    # another gain range is another sweep
    code = main(["optimize", *SMALL, "--range", "gain_k_yaw_per_s", "2", "31", "--samples", "4",
                 "--out", str(gain_sweep)])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "space.gains" in err and "different sweep" in err


@pytest.mark.parametrize("flags, match", [
    (["--range", "gain_k_yaw_per_s", "2", "30"], "sweeping a gain needs --controller arc"),
    (["--controller", "arc", "--range", "gain_k_yawn", "2", "30"],
     "'gain_k_yawn' is not a gain that can be swept (choose from " + ", ".join(f"gain_{g}" for g in GAINS) + ")"),
    (["--controller", "arc", "--range", "gain_rate_hz", "20", "100"], "control period must stay a whole number"),
    (["--controller", "arc", "--range", "gain_servo_efficiency", "0.2", "0.5"], "no gain of the law"),
    (["--controller", "arc", "--range", "gain_k_yaw_per_s", "-1", "30"],
     "range of gain_k_yaw_per_s: controller: k_yaw_per_s must not be negative"),
    (["--controller", "arc", "--range", "gain_soft_speed_m_s", "0", "0.1"],
     "range of gain_soft_speed_m_s: controller: soft_speed_m_s must be positive"),
    (["--controller", "arc", "--range", "gain_k_heading", "2", "1"],
     "range of gain_k_heading: lower bound 2 above upper bound 1"),
    (["--controller", "arc", "--range", "gain_k_heading", "1", "x"], "gain_k_heading needs two numbers"),
])
@pytest.mark.parametrize("command", ["optimize", "compare"])
def test_a_bad_gain_range_is_one_line_exit_2(tmp_path, capsys, command, flags, match):
    where = ["--radius", "0.6"] if command == "optimize" else ["--radii", "0.6"]
    code = main([command, *where, "--samples", "2", *flags, "--out", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert match in err
    assert not (tmp_path / "out").exists()


def test_a_sweep_file_may_give_gain_ranges(tmp_path):
    from sandsteer.sweep.options import read_sweep_file

    path = tmp_path / "sweep.toml"
    path.write_text('radius = 0.6\ncontroller = "arc"\n[ranges]\ngain_speed_authority = [0.2, 0.8]\n', "utf-8")
    assert sweep_config(read_sweep_file(path)).space.gains == {"speed_authority": (0.2, 0.8)}
    path.write_text('radius = 0.6\ncontroller = "arc"\n[ranges]\ngain_speed = [0.2, 0.8]\n', "utf-8")
    with pytest.raises(InputError, match=r"\[ranges\]: 'gain_speed' is not a gain"):
        read_sweep_file(path)


def test_compare_shows_each_optimum_s_swept_gains():
    from sandsteer.optimize.compare import comparison_rows, comparison_table

    def record(run_id, e, gains):
        return {"radius_m": 0.6, "run_id": run_id, "steer_deg": [5.0, 4.0], "rpm": [6.0] * 4, "eps_rms_m": 0.001,
                "eps_rms_rel": 0.001 / 0.6, "e_dist_J_per_m": e, "objective": "elec", "feasible_runs": 1,
                "total_runs": 2, "gains": gains}

    rows = comparison_rows([(0.6, record(3, 150.0, {"k_yaw_per_s": 12.5}), record(None, None, None))])
    markdown, frame = comparison_table(rows)
    assert markdown.splitlines()[0].endswith("| gains |") and "| k_yaw_per_s 12.5 |" in markdown
    assert frame["gain_k_yaw_per_s"].tolist()[0] == 12.5 and np.isnan(frame["gain_k_yaw_per_s"].tolist()[1])
    plain = comparison_rows([(0.6, {k: v for k, v in record(3, 150.0, None).items() if k != "gains"},
                              {k: v for k, v in record(4, 160.0, None).items() if k != "gains"})])
    markdown, frame = comparison_table(plain)
    assert "gains" not in markdown and not any(c.startswith("gain_") for c in frame.columns)


def test_the_parameter_panels_show_each_swept_gain_too(gain_sweep):
    from sandsteer.optimize.figures import parameter_panels

    results = pd.read_parquet(gain_sweep / "results")
    fig = parameter_panels(results)
    assert len(fig.axes) == 14  # 2 x (5 parameters + 2 gains)
    ok = results[results["status"].eq("ok")]
    for j, column in ((5, "gain_k_cross_per_s"), (6, "gain_k_yaw_per_s")):
        assert fig.axes[j].get_xlabel() == f"{column[5:]} (swept gain)"
        np.testing.assert_array_equal(fig.axes[j].collections[0].get_offsets()[:, 0], ok[column])
        np.testing.assert_array_equal(fig.axes[7 + j].collections[0].get_offsets()[:, 1], ok["e_dist_elec_J_per_m"])
