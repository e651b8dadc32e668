"""What a sweep folder keeps safe: --fresh clears only what a sweep wrote, one command at a time
holds a folder, a failed selection keeps the last good one, every results part is checked
against its SHA-256, and selecting again reuses an optimum/ made from the same run."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from sandsteer.cli import main
from tests.sweep.test_sweep_cli import SMALL, _snapshot
from tests.unit.cli_checks import assert_one_line_error

TINY = ["--radius", "0.6", "--samples", "2", "--wheel", "smooth", "--duration", "1", "--workers", "1"]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """A finished sweep of 4 runs with an optimum (runs of 2 s do not complete the arc)."""
    out = tmp_path_factory.mktemp("safety") / "sweep"
    assert main(["optimize", *SMALL, "--allow-incomplete", "--no-figures", "--out", str(out)]) == 0
    return out


@pytest.fixture
def copy(sweep, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(sweep, out)
    return out


# --- item 1: --fresh ---------------------------------------------------------------------------


def test_fresh_refuses_a_folder_that_holds_no_sweep_and_deletes_nothing(tmp_path, capsys):
    out = tmp_path / "F"
    (out / "optimum").mkdir(parents=True)
    (out / "results").mkdir()
    (out / "table.md").write_text("x\n")
    (out / "best.json").write_text("{}\n")
    (out / "optimum" / "important.txt").write_text("y\n")
    pd.DataFrame({"a": [1]}).to_parquet(out / "results" / "mine.parquet")
    before = _snapshot(out)
    code = main(["optimize", "--fresh", *TINY, "--out", str(out)])
    out_text, err = capsys.readouterr()
    assert_one_line_error(code, out_text, err)
    assert "holds no sweep" in err and "--fresh" not in err.split("holds no sweep")[1]
    assert _snapshot(out) == before


def test_fresh_refuses_a_folder_whose_manifest_is_not_a_sweeps(tmp_path, capsys):
    out = tmp_path / "F"
    (out / "optimum").mkdir(parents=True)
    (out / "manifest.json").write_text('{"project": "not a sweep"}\n')
    (out / "optimum" / "important.txt").write_text("y\n")
    before = _snapshot(out)
    code = main(["optimize", "--fresh", *TINY, "--out", str(out)])
    out_text, err = capsys.readouterr()
    assert_one_line_error(code, out_text, err)
    assert "manifest.json" in err and _snapshot(out) == before


def test_fresh_on_a_sweep_removes_only_what_the_sweep_wrote(copy, capsys):
    (copy / "optimum" / "notes.txt").write_text("mine\n")
    (copy / "analysis.ipynb").write_text("{}\n")
    old_parts = {p.name for p in (copy / "results").glob("part-*.parquet")}
    code = main(["optimize", "--fresh", *TINY, "--allow-incomplete", "--no-figures", "--out", str(copy)])
    capsys.readouterr()
    assert code == 0
    assert (copy / "optimum" / "notes.txt").read_text() == "mine\n"
    assert (copy / "analysis.ipynb").exists()
    assert not old_parts & {p.name for p in (copy / "results").glob("part-*.parquet")}
    assert sorted(pd.read_parquet(copy / "results")["run_id"]) == [0, 1]
    assert json.loads((copy / "manifest.json").read_text())["runs"] == 2
    assert (copy / "optimum" / "trajectory.parquet").exists()


# --- item 2: one command at a time -------------------------------------------------------------


def test_a_second_command_on_a_folder_in_use_is_refused_and_a_dead_holder_does_not_block(tmp_path, capsys):
    out = tmp_path / "busy"
    flags = ["--radius", "0.6", "--samples", "8", "--wheel", "smooth", "--duration", "2", "--workers", "1",
             "--allow-incomplete", "--no-figures", "--out", str(out)]
    proc = subprocess.Popen([sys.executable, "-m", "sandsteer", "optimize", *flags], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and len(list((out / "results").glob("*.parquet"))) < 1:
            time.sleep(0.05)
        assert proc.poll() is None, "the first sweep should still be running"
        for argv in (["optimize", *flags], ["select", str(out), "--allow-incomplete", "--no-figures"]):
            code = main(argv)
            out_text, err = capsys.readouterr()
            assert code == 1, err
            assert len(err.splitlines()) == 1 and "in use by another sandsteer command" in err
            assert f"pid {proc.pid}" in err
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    # the killed holder's lock went with it: the sweep resumes, every run stored once
    assert main(["optimize", "--out", str(out), "--allow-incomplete", "--no-figures"]) == 0
    ids = pd.read_parquet(out / "results")["run_id"].tolist()
    assert sorted(ids) == list(range(8))


def test_compare_refuses_a_sweep_folder_in_use(tmp_path, capsys):
    study = tmp_path / "study"
    (study / "r0.6_ds").mkdir(parents=True)
    holder = subprocess.Popen([sys.executable, "-c", "import time\n"
                               "from sandsteer.sweep.store import folder_lock\n"
                               f"with folder_lock({str(study / 'r0.6_ds')!r}):\n"
                               "    print('held', flush=True)\n"
                               "    time.sleep(120)\n"], stdout=subprocess.PIPE, text=True,
                              start_new_session=True)
    base = ["compare", "--radii", "0.6", *TINY[2:], "--allow-incomplete", "--no-figures", "--out", str(study)]
    try:
        assert holder.stdout.readline() == "held\n"
        code = main(base)
        out, err = capsys.readouterr()
        assert code == 1
        assert "r0.6_ds: in use by another sandsteer command" in err.strip().splitlines()[-1]
        assert not (study / "comparison.md").exists()
    finally:
        os.killpg(holder.pid, signal.SIGKILL)
        holder.communicate()
    assert main(base) == 0
    capsys.readouterr()


# --- item 3: a failed selection keeps the last good one ----------------------------------------


def test_a_select_with_no_feasible_run_keeps_the_previous_selection(copy, capsys):
    kept = {name: (copy / name).read_bytes() for name in ("best.json", "table.md", "pareto.csv")}
    optimum = _snapshot(copy / "optimum")
    code = main(["select", str(copy), "--eps-acc-rel", "0.01", "--json"])  # and completion required
    out, err = capsys.readouterr()
    assert code == 3
    assert json.loads(out)["run_id"] is None  # the selection just made
    assert len(err.splitlines()) == 1 and "no feasible run" in err
    previous = json.loads(kept["best.json"])
    assert f"kept the previous selection (run {previous['run_id']}" in err
    assert {name: (copy / name).read_bytes() for name in kept} == kept
    assert _snapshot(copy / "optimum") == optimum


def test_a_first_selection_with_no_feasible_run_writes_a_null_best(tmp_path, capsys):
    out = tmp_path / "n"
    code = main(["optimize", *TINY, "--no-figures", "--out", str(out), "--json"])
    printed = json.loads(capsys.readouterr()[0])
    assert code == 3 and printed["run_id"] is None
    assert json.loads((out / "best.json").read_text()) == printed and not (out / "optimum").exists()


# --- item 7: checksums of the results parts ----------------------------------------------------


def _flip_a_stored_value(part):
    """Flip the lowest mantissa byte of one stored eps_rms_m value: the file stays valid
    Parquet and reads back one number slightly changed."""
    import numpy as np

    value = float(pd.read_parquet(part)["eps_rms_m"].iloc[0])
    data = bytearray(part.read_bytes())
    at = bytes(data).find(np.float64(value).tobytes())
    assert at >= 0, "the value is stored plainly (dictionary page)"
    data[at] ^= 0x01
    part.write_bytes(bytes(data))
    changed = float(pd.read_parquet(part)["eps_rms_m"].iloc[0])
    assert changed != value  # this flip would otherwise go unnoticed


def test_a_damaged_part_is_named_in_one_line_by_select_and_by_a_resume(copy, capsys):
    part = sorted((copy / "results").glob("part-*.parquet"))[1]
    _flip_a_stored_value(part)
    before = _snapshot(copy)
    for argv in (["select", str(copy), "--allow-incomplete", "--no-figures"],
                 ["optimize", "--out", str(copy), "--allow-incomplete", "--no-figures"]):
        code = main(argv)
        out, err = capsys.readouterr()
        assert_one_line_error(code, out, err)
        assert f"{part.name}: damaged" in err and "remove it" in err
        assert _snapshot(copy) == before
    # removing it is enough: the resume redoes its runs
    part.unlink()
    assert main(["optimize", "--out", str(copy), "--allow-incomplete", "--no-figures"]) == 0
    assert sorted(pd.read_parquet(copy / "results")["run_id"]) == [0, 1, 2, 3]


def test_every_part_is_indexed_with_its_sha256(sweep):
    import hashlib

    lines = (sweep / "results.sha256").read_text().splitlines()
    listed = dict(reversed(line.split("  ", 1)) for line in lines)
    parts = sorted((sweep / "results").glob("part-*.parquet"))
    assert sorted(listed) == [f"results/{p.name}" for p in parts]
    for p in parts:
        assert listed[f"results/{p.name}"] == hashlib.sha256(p.read_bytes()).hexdigest()


def test_a_part_missing_from_the_index_is_refused(copy, capsys):
    part = sorted((copy / "results").glob("part-*.parquet"))[0]
    shutil.copy(part, copy / "results" / "part-99999999-foreign.parquet")
    code = main(["select", str(copy)])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "part-99999999-foreign.parquet: not in results.sha256" in err


def test_an_old_store_without_an_index_is_read_and_indexed_on_the_next_write(copy, capsys):
    (copy / "results.sha256").unlink()
    assert main(["select", str(copy), "--allow-incomplete", "--no-figures"]) == 0
    assert not (copy / "results.sha256").exists()  # reading never writes the index
    assert main(["optimize", "--out", str(copy), "--allow-incomplete", "--no-figures"]) == 0
    capsys.readouterr()
    assert len((copy / "results.sha256").read_text().splitlines()) == len(list((copy / "results").glob("*.parquet")))


# --- item 18: selecting again reuses the optimum -----------------------------------------------


def test_select_reuses_an_optimum_made_from_the_same_run_of_the_same_sweep(copy, capsys, monkeypatch):
    from sandsteer.optimize import outputs

    made = json.loads((copy / "optimum" / "source.json").read_text())
    manifest = json.loads((copy / "manifest.json").read_text())
    best = json.loads((copy / "best.json").read_text())
    assert made["run_id"] == best["run_id"] and made["config_hash"] == manifest["config_hash"]
    before = _snapshot(copy / "optimum")

    def no_simulation(*args, **kwargs):
        raise AssertionError("the optimum was simulated again")

    monkeypatch.setattr(outputs, "_write_optimum", no_simulation)
    # a looser threshold selects the same run
    assert main(["select", str(copy), "--allow-incomplete", "--no-figures", "--eps-acc-rel", "0.5"]) == 0
    assert _snapshot(copy / "optimum") == before
    monkeypatch.undo()
    # an optimum/ with a file missing is made again
    (copy / "optimum" / "forces.png").unlink()
    assert main(["select", str(copy), "--allow-incomplete", "--no-figures"]) == 0
    capsys.readouterr()
    assert (copy / "optimum" / "forces.png").exists()
    assert json.loads((copy / "optimum" / "source.json").read_text()) == made
