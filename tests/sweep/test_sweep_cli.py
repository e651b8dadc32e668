"""``sandsteer optimize | select | compare`` from the command line: JSON contract, resume,
--config, and bad input refused with one line, exit 2 and nothing in DIR changed."""

import json

import pytest

from sandsteer.cli import main
from tests.unit.cli_checks import assert_one_line_error

SMALL = ["--radius", "0.6", "--samples", "4", "--wheel", "smooth", "--duration", "2", "--workers", "1"]


def _snapshot(folder):
    """Every file's bytes, but the lock's (it names the last command that held the folder)."""
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
            and p.name != ".lock"}


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "sweep"
    assert main(["optimize", *SMALL, "--allow-incomplete", "--no-figures", "--out", str(out)]) == 0
    return out


def test_optimize_json_is_best_json_and_resume_redoes_nothing(sweep, capsys):
    before = _snapshot(sweep / "results")
    code = main(["optimize", "--out", str(sweep), "--allow-incomplete", "--no-figures", "--json"])
    out, err = capsys.readouterr()
    assert code == 0
    record = json.loads(out)  # exactly one JSON object on stdout
    assert record == json.loads((sweep / "best.json").read_text())
    assert record["total_runs"] == 4 and record["feasible_runs"] >= 1 and record["run_id"] is not None
    for key in ("run_id", "steer_deg", "rpm", "ratios", "eps_rms_m", "eps_rms_rel", "e_dist_J_per_m", "objective",
                "feasible_runs", "total_runs"):
        assert key in record
    assert _snapshot(sweep / "results") == before  # options left out came from the manifest
    assert (sweep / "optimum" / "trajectory.parquet").exists()


def test_select_with_no_feasible_run_exits_3_and_keeps_the_previous_best(sweep, capsys):
    before = (sweep / "best.json").read_bytes()
    code = main(["select", str(sweep), "--json"])  # completion required: 2 s runs never finish the arc
    out, err = capsys.readouterr()
    assert code == 3
    record = json.loads(out)
    assert record["run_id"] is None and record["feasible_runs"] == 0
    assert len(err.splitlines()) == 1 and "most accurate has eps_RMS" in err and "kept the previous selection" in err
    assert (sweep / "best.json").read_bytes() == before
    assert (sweep / "optimum" / "trajectory.parquet").exists()


@pytest.mark.parametrize(("flags", "match"), [
    (["--radius", "0.45"], "holds a different sweep (radius_m differs"),
    (["--seed", "1"], "seed differs"),
    (["--range", "ratio_fr", "1.0", "0.5"], "lower bound 1 above upper bound 0.5"),
    (["--range", "ratio_rl", "-0.5", "1.0"], "speed ratios cannot be negative"),
    (["--samples", "0"], "--samples must be a positive whole number"),
    (["--radius", "0"], "must be positive"),
    (["--radius", "-1"], "must be positive"),
    (["--eps-acc", "0"], "must be positive"),
    (["--eps-acc-rel", "-0.1"], "must be positive"),
    (["--eps-acc", "0.01", "--eps-acc-rel", "0.05"], "not both"),
    (["--workers", "0"], "--workers must be at least 1"),
    (["--medium", "nonsense"], "unknown medium"),
    (["--range", "steer_xx", "0", "1"], "unknown parameter"),
    # the design's fastest wheel, 1.5 x 500 RPM, is beyond what a command may ask (600 RPM)
    (["--ref-rpm", "500"], "wheel speed FR 750 RPM outside -600-600 RPM"),
    (["--duration", "1e12"], "--duration 1e+12 s: outside (0, 3600] s"),
])
def test_bad_input_is_refused_and_dir_is_unchanged(sweep, capsys, flags, match):
    before = _snapshot(sweep)
    code = main(["optimize", "--out", str(sweep), *flags])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert match in err
    assert _snapshot(sweep) == before


def test_select_refuses_bad_thresholds_and_missing_sweeps(sweep, tmp_path, capsys):
    before = _snapshot(sweep)
    for argv in (["select", str(sweep), "--eps-acc", "-1"], ["select", str(tmp_path / "none")]):
        code = main(argv)
        out, err = capsys.readouterr()
        assert_one_line_error(code, out, err)
    assert _snapshot(sweep) == before


def test_select_on_a_sweep_with_no_finished_run_says_so(tmp_path, capsys):
    from sandsteer.geometry.wheels import SmoothWheel
    from sandsteer.rover.spec import RoverSpec
    from sandsteer.sweep.config import SweepConfig
    from sandsteer.sweep.store import SweepStore

    config = SweepConfig(0.6, samples=4, rover=RoverSpec(wheel=SmoothWheel()))
    SweepStore.create_or_resume(tmp_path / "s", config.identity(), config.design())
    code = main(["select", str(tmp_path / "s")])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "no run has finished yet (0 of 4)" in err


def test_a_config_file_describes_the_sweep_and_flags_override_it(tmp_path, capsys):
    config = tmp_path / "sweep.toml"
    config.write_text('radius = 0.45\nsamples = 2\nwheel = "smooth"\nduration = 1.0\nworkers = 1\n'
                      'strategy = "ds"\nallow_incomplete = true\nfigures = false\n'
                      '[ranges]\nratio_fr = [1.0, 1.2]\n', encoding="utf-8")
    code = main(["optimize", "--config", str(config), "--samples", "3", "--out", str(tmp_path / "s"), "--json"])
    out, _ = capsys.readouterr()
    assert code == 0
    runs = json.loads((tmp_path / "s" / "manifest.json").read_text())["runs"]
    manifest = json.loads((tmp_path / "s" / "manifest.json").read_text())["identity"]
    assert manifest["radius_m"] == 0.45 and runs == 3 and manifest["space"]["strategy"] == "ds"
    assert manifest["space"]["ranges"]["ratio_fr"] == [1.0, 1.2]
    assert manifest["space"]["ranges"]["steer_fl_deg"] == [0.0, 0.0]
    assert json.loads(out)["total_runs"] == 3
    config.write_text("radius = 0.45\nsampels = 2\n", encoding="utf-8")
    code = main(["optimize", "--config", str(config), "--out", str(tmp_path / "t")])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "unknown key 'sampels'" in err and not (tmp_path / "t").exists()


def test_compare_gives_fs_and_ds_per_radius_with_the_saving(tmp_path, capsys):
    code = main(["compare", "--radii", "0.6", "--samples", "2", "--wheel", "smooth", "--duration", "1",
                 "--workers", "1", "--allow-incomplete", "--no-figures", "--out", str(tmp_path / "study"), "--json"])
    out, _ = capsys.readouterr()
    assert code == 0
    rows = json.loads(out)["rows"]
    assert [(r["radius_m"], r["strategy"]) for r in rows] == [(0.6, "fs"), (0.6, "ds")]
    fs, ds = rows
    assert ds["steer_deg"] == [0.0, 0.0]
    assert fs["saving_rel"] == pytest.approx((ds["e_dist_J_per_m"] - fs["e_dist_J_per_m"]) / ds["e_dist_J_per_m"])
    for name in ("comparison.md", "comparison.csv", "r0.6_fs/best.json", "r0.6_ds/best.json"):
        assert (tmp_path / "study" / name).exists(), name


def test_compare_with_no_feasible_run_for_any_strategy_exits_3_as_optimize_does(tmp_path, capsys):
    """1 s runs never complete the arc: no sweep has a feasible run. The table, the files and the
    JSON are still written, and the last stderr line says there is nothing to compare."""
    code = main(["compare", "--radii", "0.6", "--samples", "2", "--wheel", "smooth", "--duration", "1",
                 "--workers", "1", "--out", str(tmp_path / "study"), "--json"])
    out, err = capsys.readouterr()
    assert code == 3
    rows = json.loads(out)["rows"]
    assert [r["run_id"] for r in rows] == [None, None]
    assert err.splitlines()[-1] == "sandsteer: no feasible run for any strategy at any radius: nothing to compare"
    for name in ("comparison.md", "comparison.csv", "comparison.png", "r0.6_fs/best.json", "r0.6_ds/best.json"):
        assert (tmp_path / "study" / name).exists(), name
    # again without figures: the earlier comparison's figure goes with the tables it showed
    code = main(["compare", "--radii", "0.6", "--samples", "2", "--wheel", "smooth", "--duration", "1",
                 "--workers", "1", "--no-figures", "--out", str(tmp_path / "study")])
    capsys.readouterr()
    assert code == 3
    assert (tmp_path / "study" / "comparison.md").exists() and not (tmp_path / "study" / "comparison.png").exists()


def test_an_unreachable_scheduler_is_refused_before_anything_is_written(tmp_path, capsys, monkeypatch):
    """With a 1 s connect timeout instead of the default 10 s: the refusal is the same, only
    the idle wait on the refused port is shorter (the default's bound: test_cluster.py)."""
    from sandsteer.sweep.executors import dask as sweep_dask

    monkeypatch.setattr(sweep_dask, "CONNECT_TIMEOUT_S", 1.0)
    code = main(["optimize", *SMALL, "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "s")])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "--scheduler tcp://127.0.0.1:9: cannot connect" in err
    assert not (tmp_path / "s").exists()


def test_prune_on_resume_keeps_the_manifest_threshold_and_selects_at_it(tmp_path, capsys):
    out = str(tmp_path / "p")
    args = ["optimize", "--radius", "0.45", "--samples", "2", "--wheel", "smooth", "--duration", "1",
            "--workers", "1", "--no-figures", "--allow-incomplete", "--json", "--out", out]
    assert main([*args, "--prune", "--eps-acc", "0.0225"]) == 0
    capsys.readouterr()
    # 0.05 x 0.45 m, and --prune with the threshold left out, are the same sweep
    for extra in (["--prune", "--eps-acc-rel", "0.05"], ["--prune"], []):
        code = main([*args, *extra])
        out_text, err = capsys.readouterr()
        assert code == 0, err
        assert json.loads(out_text)["eps_acc_m"] == 0.0225


def test_a_config_file_names_files_relative_to_itself(tmp_path, capsys):
    from sandsteer.geometry.io import export_stl
    from sandsteer.geometry.wheels import SmoothWheel

    folder = tmp_path / "cfg"
    folder.mkdir()
    export_stl(SmoothWheel().mesh(), folder / "w.stl")
    (folder / "sand.toml").write_text('base = "quartz_sand"\nname = "my sand"\n', encoding="utf-8")
    (folder / "s.toml").write_text('radius = 0.6\nsamples = 2\nwheel = "w.stl"\nmedium = "sand.toml"\n'
                                   'duration = 1.0\nworkers = 1\nfigures = false\nallow_incomplete = true\n',
                                   encoding="utf-8")
    code = main(["optimize", "--config", str(folder / "s.toml"), "--out", str(tmp_path / "o"), "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    identity = json.loads((tmp_path / "o" / "manifest.json").read_text())["identity"]
    assert 'name = "my sand"' in identity["medium_toml"] and identity["wheel_file_sha256"]


def test_a_changed_mesh_file_is_a_different_sweep(tmp_path, capsys):
    from sandsteer.geometry.io import export_stl
    from sandsteer.geometry.wheels import GrouserWheel, SmoothWheel

    mesh = tmp_path / "w.stl"
    export_stl(SmoothWheel().mesh(), mesh)
    args = ["optimize", "--radius", "0.6", "--samples", "2", "--wheel", str(mesh), "--duration", "1",
            "--workers", "1", "--no-figures", "--allow-incomplete", "--out", str(tmp_path / "o")]
    assert main(args) == 0
    capsys.readouterr()
    export_stl(GrouserWheel().mesh(), mesh)
    before = _snapshot(tmp_path / "o")
    code = main(args)
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "wheel_file_sha256 differs" in err and _snapshot(tmp_path / "o") == before


def test_an_unknown_objective_is_refused_before_any_run(tmp_path, capsys):
    code = main(["optimize", *SMALL, "--config", _write(tmp_path / "c.toml", 'objective = "foo"\n'),
                 "--out", str(tmp_path / "o")])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "unknown objective 'foo'" in err and not (tmp_path / "o").exists()


def test_damaged_folders_give_one_line(sweep, tmp_path, capsys):
    import shutil

    broken = tmp_path / "broken"
    shutil.copytree(sweep, broken)
    part = sorted((broken / "results").glob("*.parquet"))[0]
    part.write_bytes(b"")
    code = main(["select", str(broken)])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert f"{part.name}: damaged" in err  # its SHA-256 is not the index's
    (broken / "results.sha256").unlink()  # a store older than the index: parts are not checked
    code = main(["select", str(broken)])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "not a readable results file" in err
    manifest = json.loads((broken / "manifest.json").read_text())
    manifest["identity"]["samples"] = 5  # edited by hand, hash left as it was
    (broken / "manifest.json").write_text(json.dumps(manifest))
    code = main(["select", str(broken)])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "does not match its hash" in err


def test_a_folder_left_by_a_kill_during_creation_does_not_block(tmp_path):
    out = tmp_path / "k"
    (out / "results").mkdir(parents=True)
    (out / ".design.parquet.abc.tmp").write_bytes(b"partial")
    assert main(["optimize", *SMALL, "--allow-incomplete", "--no-figures", "--out", str(out)]) == 0


def test_compare_grows_its_sweeps_and_refuses_a_mismatched_folder_before_running_anything(tmp_path, capsys):
    base = ["compare", "--wheel", "smooth", "--duration", "1", "--workers", "1", "--allow-incomplete",
            "--no-figures", "--json", "--out", str(tmp_path / "c")]
    assert main([*base, "--samples", "2", "--radii", "0.6"]) == 0
    capsys.readouterr()
    kept = {name: _snapshot(tmp_path / "c" / name / "results") for name in ("r0.6_fs", "r0.6_ds")}
    assert main([*base, "--samples", "3", "--radii", "0.6"]) == 0  # grown: one run more each
    out, err = capsys.readouterr()
    assert [r["total_runs"] for r in json.loads(out)["rows"]] == [3, 3] and "grown from 2 to 3 runs" in err
    for name, parts in kept.items():
        now = _snapshot(tmp_path / "c" / name / "results")
        assert len(now) == len(parts) + 1 and {k: now[k] for k in parts} == parts
        assert json.loads((tmp_path / "c" / name / "manifest.json").read_text())["runs"] == 3
    assert main([*base, "--samples", "1", "--radii", "0.6"]) == 0  # fewer: the first run of each
    out, err = capsys.readouterr()
    assert [r["total_runs"] for r in json.loads(out)["rows"]] == [1, 1] and "first 1 of the 3 runs" in err
    code = main([*base, "--seed", "1", "--radii", "0.9", "0.6"])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "r0.6_fs holds a different sweep (seed differs)" in err and not (tmp_path / "c" / "r0.9_fs").exists()


def test_optimize_grows_a_sweep_selects_over_fewer_runs_and_reads_old_manifests(sweep, tmp_path, capsys):
    """--samples beyond the folder's design continues it (the parts stored stay as they are),
    fewer selects over the first runs and removes nothing; a manifest written before the
    identity left the number of runs out (its hash covering "samples") resumes unchanged and
    is rewritten without it when it grows."""
    import shutil

    from sandsteer.sweep.store import config_hash

    grown = tmp_path / "grown"
    shutil.copytree(sweep, grown)
    args = ["optimize", "--out", str(grown), "--allow-incomplete", "--no-figures", "--json"]
    parts = _snapshot(grown / "results")
    assert main([*args, "--samples", "6"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["total_runs"] == 6 and "sweep grown from 4 to 6 runs (the first 4 kept)" in err
    now = _snapshot(grown / "results")
    assert len(now) == len(parts) + 2 and {k: now[k] for k in parts} == parts
    design = {name: (grown / name).read_bytes() for name in ("manifest.json", "design.parquet")}
    assert main([*args, "--samples", "3"]) == 0
    out, err = capsys.readouterr()
    record = json.loads(out)
    assert record["total_runs"] == 3 and record["design_runs"] == 3 and record["stored_design_runs"] == 6
    assert "selection over the first 3 of the 6 runs" in err
    assert _snapshot(grown / "results") == now
    assert {name: (grown / name).read_bytes() for name in design} == design
    assert main(args) == 0 and json.loads(capsys.readouterr()[0])["total_runs"] == 6  # the whole design again

    old = tmp_path / "old"
    shutil.copytree(sweep, old)
    manifest = json.loads((old / "manifest.json").read_text())
    manifest["identity"]["samples"] = manifest["runs"]
    manifest["config_hash"] = config_hash(manifest["identity"])
    (old / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    results, text = _snapshot(old / "results"), (old / "manifest.json").read_bytes()
    args[2] = str(old)
    assert main(args) == 0
    capsys.readouterr()
    assert _snapshot(old / "results") == results and (old / "manifest.json").read_bytes() == text
    assert main([*args, "--samples", "5"]) == 0
    capsys.readouterr()
    upgraded = json.loads((old / "manifest.json").read_text())
    assert upgraded["runs"] == 5 and "samples" not in upgraded["identity"]
    assert upgraded["config_hash"] == json.loads((grown / "manifest.json").read_text())["config_hash"]


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return str(path)


@pytest.mark.parametrize("argv", [
    ["optimize", "--radius", "1e300"],
    ["optimize", "--radius", "0.01"],
    ["compare", "--radii", "0.6", "1e300"],
])
def test_an_implausible_radius_is_refused_before_anything_is_written(tmp_path, capsys, argv):
    """R outside 0.05-20 m used to be swept, every run stored as failed, and a 300-digit
    threshold printed."""
    code = main([*argv, "--samples", "4", "--workers", "1", "--out", str(tmp_path / "o")])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "radius" in err and "0.05-20 m" in err
    assert not (tmp_path / "o").exists()


def test_a_full_disk_at_the_selection_is_one_line_exit_1_and_keeps_the_store(tmp_path, capsys, monkeypatch):
    """The runs are stored, then the disk fills up at the selection's figures: one line with
    the file and the free space, status 1, the store whole (a rerun resumes with nothing to
    redo) and no temporary file."""
    import errno
    import os

    import matplotlib.figure

    from sandsteer.sweep.store import SweepStore

    def full_disk(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    out = tmp_path / "sweep"
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full_disk)
    code = main(["optimize", *SMALL, "--allow-incomplete", "--out", str(out)])
    stdout, err = capsys.readouterr()
    assert code == 1 and stdout == "", err
    assert "Traceback" not in err and "Error" not in err, err  # progress lines, then the one error line
    last = err.splitlines()[-1]
    # the first figure written is the optimum's, simulated into a staging folder beside the old one
    assert last.startswith(f"sandsteer: error: no space left on the device to write {out / '.optimum-new'}/"), err
    assert "free there); make room and run the command again" in last
    assert sorted(SweepStore.open(out).done_ids()) == [0, 1, 2, 3]
    assert not list(tmp_path.rglob("*.tmp")) and not (out / ".optimum-new").exists()


def test_a_stored_design_that_is_not_the_drawn_one_is_refused(sweep, tmp_path, capsys):
    """Growing (or resuming) runs the drawn design's points beside the stored ones: where the
    two differ (another SciPy, a design replaced by hand), one line, exit 2, nothing written."""
    import shutil

    import pandas as pd

    copy = tmp_path / "edited"
    shutil.copytree(sweep, copy)
    design = pd.read_parquet(copy / "design.parquet")
    design.loc[1, "ratio_rl"] += 0.25
    design.to_parquet(copy / "design.parquet", index=False)
    before = _snapshot(copy)
    code = main(["optimize", "--out", str(copy), "--samples", "6"])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "design.parquet: its first 4 runs are not the ones this sweep's design draws" in err
    assert _snapshot(copy) == before


def test_a_linearly_implicit_sweep_made_before_the_coarse_probes_resumes_as_it_ran(sweep, tmp_path, capsys):
    """A linearly implicit sweep whose Jacobian probes evaluated the run's own mesh (the default
    before the coarse probe mesh, whose manifests have no "jacobian_mesh" key: that is what
    --jacobian-mesh run writes) keeps that mesh when it is resumed and grown without the flag:
    its hash is unchanged, its first runs are byte-identical, the new ones are the own-mesh
    simulations, and the default sweep (coarse probes) is another one."""
    import pandas as pd

    from sandsteer.sweep.config import SweepConfig
    from sandsteer.sweep.context import RunContext
    from sandsteer.sweep.store import read_manifest

    out = tmp_path / "own_mesh"
    small = [a if a != "4" else "2" for a in SMALL]  # two runs, then grown to four
    assert main(["optimize", *small, "--jacobian-mesh", "run", "--allow-incomplete", "--no-figures",
                 "--out", str(out)]) == 0
    manifest = read_manifest(out)
    assert "jacobian_mesh" not in manifest["identity"] and manifest["identity"]["integrator"] == "linearly-implicit"
    before = _snapshot(out / "results")
    capsys.readouterr()
    assert main(["optimize", "--out", str(out), "--samples", "4", "--allow-incomplete", "--no-figures"]) == 0
    grown = read_manifest(out)
    assert grown["identity"] == manifest["identity"]
    config = SweepConfig.from_manifest(grown)
    assert RunContext(config).settings.jacobian_mesh == "run"
    after = _snapshot(out / "results")
    assert all(after[name] == data for name, data in before.items())
    rows = pd.read_parquet(out / "results").sort_values("run_id")
    defaults = pd.read_parquet(sweep / "results").sort_values("run_id")
    assert len(rows) == len(defaults) == 4
    fresh = tmp_path / "own_mesh_fresh"
    assert main(["optimize", *SMALL, "--jacobian-mesh", "run", "--allow-incomplete", "--no-figures",
                 "--out", str(fresh)]) == 0
    fresh_rows = pd.read_parquet(fresh / "results").sort_values("run_id")
    assert (rows["eps_rms_m"].to_numpy() == fresh_rows["eps_rms_m"].to_numpy()).all()
    assert not (rows["eps_rms_m"].to_numpy() == defaults["eps_rms_m"].to_numpy()).all()


def test_a_sweep_runs_the_integration_it_is_given_and_keeps_it_on_resume(sweep, tmp_path, capsys):
    """The default sweep runs the default integration (linearly implicit Euler at 5 ms on the
    raw contact, SPEC §5 'Step size') and records it; --study-step (the study's 2 ms
    semi-implicit step behind the 10 ms filter) reaches every run: the rows are the simulations
    with those settings, a resume without the flag keeps them, and its identity has none of the
    three integration keys, as the manifests made before they were choices (old folders keep
    their hash)."""
    import pandas as pd

    from sandsteer.rover.simulate import simulate
    from sandsteer.sweep.config import SweepConfig
    from sandsteer.sweep.context import RunContext
    from sandsteer.sweep.space import PARAMETERS
    from sandsteer.sweep.store import read_manifest

    identity = read_manifest(sweep)["identity"]
    assert (identity["integrator"], identity["contact_filter_s"], identity["jacobian_every"], identity["dt_s"],
            identity["jacobian_mesh"]) == ("linearly-implicit", 0.0, 8, 0.005, "coarse-centroid")
    out = tmp_path / "study"
    assert main(["optimize", *SMALL, "--study-step", "--allow-incomplete", "--no-figures", "--out", str(out)]) == 0
    study = read_manifest(out)["identity"]
    assert not {"integrator", "contact_filter_s", "jacobian_every", "jacobian_mesh"} & set(study)
    assert study["dt_s"] == 0.002
    config = SweepConfig.from_manifest(read_manifest(out))
    settings = RunContext(config).settings
    assert (settings.integrator, settings.contact_filter_s, settings.jacobian_every, settings.dt_s) == \
        ("semi-implicit", 0.01, 1, 0.002)
    rows = pd.read_parquet(out / "results").sort_values("run_id")
    row = rows.iloc[1]
    result = simulate(config.rover, config.medium, config.command(row[list(PARAMETERS)].to_numpy(float)),
                      config.task(), settings)
    assert result.summary["eps_rms_m"] == row["eps_rms_m"] and result.summary["steps"] == row["steps"]
    # the default integration is a different sweep: the same runs differ
    defaults = pd.read_parquet(sweep / "results").sort_values("run_id")
    assert not (defaults["eps_rms_m"].to_numpy() == rows["eps_rms_m"].to_numpy()).all()
    before = _snapshot(out / "results")
    capsys.readouterr()
    assert main(["optimize", "--out", str(out), "--allow-incomplete", "--no-figures"]) == 0
    assert _snapshot(out / "results") == before
