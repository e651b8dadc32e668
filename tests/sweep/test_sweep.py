"""Sweeps end to end (SPEC §7, Algorithm 1): determinism over workers, resume after a kill,
pruning that never discards a feasible run, failures recorded, selection files.

Small sweeps on the smooth wheel (3,060 triangles) and a 2 s T_max keep this fast."""

import dataclasses
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from sandsteer.geometry.wheels import SmoothWheel
from sandsteer.rover.spec import RoverSpec
from sandsteer.optimize.outputs import SWEEP_FIGURES, write_selection
from sandsteer.sweep.config import SweepConfig
from sandsteer.sweep.context import RunContext
from sandsteer.sweep.run import run_sweep
from sandsteer.sweep.store import SweepStore

ROVER = RoverSpec(wheel=SmoothWheel())
SMALL = SweepConfig(0.6, samples=8, rover=ROVER, duration_s=2.0)
CLI_SMALL = ["--radius", "0.6", "--samples", "8", "--wheel", "smooth", "--duration", "2"]


def _frame(store):
    return store.results().drop(columns=["wall_time_s"])


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory):
    return run_sweep(SMALL, tmp_path_factory.mktemp("w1") / "sweep", workers=1, progress=False)


def test_same_seed_gives_identical_results_with_one_or_two_workers(one_worker, tmp_path):
    two = run_sweep(SMALL, tmp_path / "w2", workers=2, progress=False)
    a, b = _frame(one_worker), _frame(two)
    assert len(a) == 8 and a["run_id"].tolist() == list(range(8))
    pd.testing.assert_frame_equal(a, b)
    # the rows are the simulations themselves: one run again gives the same numbers
    row = RunContext(SMALL).run(3, a.loc[3, ["steer_fl_deg", "steer_fr_deg", "ratio_fr", "ratio_rl", "ratio_rr"]])
    for key in ("eps_rms_m", "e_dist_elec_J_per_m", "distance_m", "steps"):
        assert row[key] == a.loc[3, key]


def test_results_are_plain_parquet_with_the_contract_columns(one_worker):
    frame = pd.read_parquet(one_worker.dir / "results")
    for column in ("run_id", "steer_fl_deg", "steer_fr_deg", "ratio_fr", "ratio_rl", "ratio_rr", "status",
                   "completed", "eps_rms_m", "eps_rms_rel", "e_dist_elec_J_per_m", "e_dist_mech_J_per_m",
                   "distance_m", "sim_time_s", "wall_time_s"):
        assert column in frame.columns, column
    assert sorted(frame["run_id"]) == list(range(8))
    assert (frame["status"] == "ok").all()
    assert frame["eps_rms_rel"].to_numpy() == pytest.approx(frame["eps_rms_m"].to_numpy() / 0.6, rel=1e-12)
    manifest = json.loads((one_worker.dir / "manifest.json").read_text())
    assert manifest["identity"]["seed"] == 0 and manifest["runs"] == 8
    assert len(pd.read_parquet(one_worker.dir / "design.parquet")) == 8


def test_rerunning_resumes_and_redoes_nothing(one_worker):
    before = {p.name: p.stat().st_mtime_ns for p in one_worker.parts()}
    again = run_sweep(SMALL, one_worker.dir, workers=1, progress=False)
    assert {p.name: p.stat().st_mtime_ns for p in again.parts()} == before


def test_a_killed_sweep_resumes_to_the_uninterrupted_result(one_worker, tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "sandsteer", "optimize", *CLI_SMALL, "--workers", "1", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and len(list((out / "results").glob("*.parquet"))) < 2:
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    partial = SweepStore.open(out).done_ids()
    assert 2 <= len(partial) < 8, "the kill should land partway through the sweep"
    resumed = run_sweep(SMALL, out, workers=1, progress=False)
    frame = resumed.results()
    assert sorted(frame["run_id"]) == list(range(8))  # every run id exactly once
    pd.testing.assert_frame_equal(_frame(resumed), _frame(one_worker))
    assert not list(out.glob(".*.tmp")) and not list((out / "results").glob(".*.tmp"))


def test_a_grown_sweep_keeps_its_runs_and_equals_a_fresh_one(one_worker, tmp_path):
    """Issue 13, made cheap: a sweep of 4 runs grown to 8 stores exactly 8 distinct runs, the
    parts of the first 4 byte for byte as they were, and equals the fresh 8-run sweep; asking
    for fewer runs afterwards runs and removes nothing."""
    out = tmp_path / "grown"
    first = run_sweep(dataclasses.replace(SMALL, samples=4), out, workers=1, progress=False)
    parts = {p.name: p.read_bytes() for p in first.parts()}
    before = first.results()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["runs"] == 4 and "samples" not in manifest["identity"]
    grown = run_sweep(SMALL, out, workers=1, progress=False)
    frame = grown.results()
    assert frame["run_id"].tolist() == list(range(8))
    assert {p.name: p.read_bytes() for p in grown.parts() if p.name in parts} == parts
    pd.testing.assert_frame_equal(frame.head(4), before)  # wall times too: the very rows stored
    pd.testing.assert_frame_equal(_frame(grown), _frame(one_worker))
    after = json.loads((out / "manifest.json").read_text())
    assert after["runs"] == 8 and after["config_hash"] == manifest["config_hash"]
    assert pd.read_parquet(out / "design.parquet").equals(SMALL.design())
    everything = {p.name: p.read_bytes() for p in grown.parts()}
    again = run_sweep(dataclasses.replace(SMALL, samples=2), out, workers=1, progress=False)
    assert {p.name: p.read_bytes() for p in again.parts()} == everything
    assert json.loads((out / "manifest.json").read_text()) == after


def test_the_prune_bound_is_the_most_samples_a_run_can_have():
    """M_max = ceil(N / k) + 1 for N steps of T_max sampled every k-th step and at the end: a
    run that lasts to T_max has exactly that many samples, so no smaller bound is provable."""
    from sandsteer.rover.simulate import SimulationSettings, max_samples, simulate
    from sandsteer.task import ArcTask

    context = RunContext(SMALL)
    for duration in (0.5, 0.503):  # 250 steps, 50 of them sampled, or 252 (the last one apart)
        settings = SimulationSettings(duration_s=duration, stop_at_sector=False, dt_s=0.002)
        result = simulate(ROVER, SMALL.medium, SMALL.command([5.0, 5.0, 1.0, 1.0, 1.0]), ArcTask(0.6), settings,
                          wheels=context.wheels)
        steps = result.summary["steps"]
        assert steps == math.ceil(duration / 0.002 - 1e-9)
        assert len(result.trajectory["time_s"]) == max_samples(duration, 0.002, 5) == math.ceil(steps / 5) + 1


def test_pruning_never_discards_a_feasible_run(tmp_path):
    """SPEC §7 --prune: eps_RMS^2 >= (partial sum of squared arc distances) / M_max, M_max the
    most samples a run of T_max can have, so a pruned run would have missed eps_acc; with
    eps_acc = 4 mm some of these runs are pruned. One worker, in this process: pruning is decided
    within a run, whichever process runs it (and the table does not depend on the workers, the
    first test above)."""
    eps = 0.004
    config = SweepConfig(0.6, samples=16, rover=ROVER, duration_s=4.0)
    full = run_sweep(config, tmp_path / "full", workers=1, progress=False).results()
    pruned = run_sweep(SweepConfig(0.6, samples=16, rover=ROVER, duration_s=4.0, prune_eps_m=eps),
                       tmp_path / "pruned", workers=1, progress=False).results()
    was_pruned = pruned["status"] == "pruned"
    assert 0 < was_pruned.sum() < 16
    assert (full.loc[was_pruned, "eps_rms_m"] > eps).all()
    # a pruned run stops early; every other run is the same run
    assert (pruned.loc[was_pruned, "sim_time_s"] < full.loc[was_pruned, "sim_time_s"]).all()
    kept = ~was_pruned
    pd.testing.assert_frame_equal(pruned[kept].drop(columns="wall_time_s"), full[kept].drop(columns="wall_time_s"))
    feasible = lambda f: set(f.loc[(f["status"] == "ok") & (f["eps_rms_m"] <= eps), "run_id"])
    assert feasible(pruned) == feasible(full) and feasible(full)


def test_a_failing_run_is_recorded_and_the_sweep_goes_on(tmp_path, monkeypatch):
    from sandsteer.sweep import context as sweep_context

    real = sweep_context.simulate

    def flaky(rover, medium, command, *args, **kwargs):
        if command.wheel_rpm[1] == SMALL.design().loc[2, "ratio_fr"] * 6.0:
            raise RuntimeError("solver\nexploded")
        return real(rover, medium, command, *args, **kwargs)

    monkeypatch.setattr(sweep_context, "simulate", flaky)
    frame = run_sweep(SMALL, tmp_path / "flaky", workers=1, progress=False).results()
    assert frame.loc[2, "status"] == "failed: RuntimeError: solver exploded"
    assert not frame.loc[2, "completed"] and math.isnan(frame.loc[2, "eps_rms_m"])
    assert (frame.drop(index=2)["status"] == "ok").all()


def test_soft_sand_fails_runs_with_their_reason_not_the_sweep(tmp_path):
    mud = SMALL.medium.with_overrides(zeta_N_per_m3=5e4, name="soft")
    config = SweepConfig(0.6, samples=2, rover=ROVER, medium=mud, duration_s=5.0)
    frame = run_sweep(config, tmp_path / "mud", workers=1, progress=False).results()
    assert (frame["status"] == "failed: a wheel centre sank below the surface").all()


def test_selection_files_and_no_feasible_run(one_worker):
    record, refined, message = write_selection(one_worker, 0.05, allow_incomplete=True, figures=False,
                                               optimum=False)
    results = one_worker.results()
    best = results.loc[results["e_dist_elec_J_per_m"].idxmin()]
    assert record["run_id"] == best["run_id"] and message is None and refined is None
    assert record["rpm"] == pytest.approx([6.0, 6.0 * best["ratio_fr"], 6.0 * best["ratio_rl"], 6.0 * best["ratio_rr"]])
    assert json.loads((one_worker.dir / "best.json").read_text()) == record
    # the runs end at T_max = 2 s, far from completing the arc: by default none is feasible
    record, _, message = write_selection(one_worker, 0.05, figures=False, optimum=False)
    assert record["run_id"] is None and record["feasible_runs"] == 0 and record["total_runs"] == 8
    assert message.startswith("no feasible run: none of 8 runs") and "the most accurate has eps_RMS" in message


def test_refine_improves_or_keeps_the_best_sample_within_its_budget(one_worker):
    results_before = {p.name: p.read_bytes() for p in one_worker.parts()}
    record, refined, _ = write_selection(one_worker, 0.05, allow_incomplete=True, figures=False, optimum=False,
                                         refine_budget=6, refine_starts=2)
    assert refined["extra_simulations"] <= 6 and refined["budget"] == 6
    assert refined["best_sample"]["run_id"] == record["run_id"]
    assert refined["refined"]["e_dist_J_per_m"] <= record["e_dist_J_per_m"]
    assert refined["refined"]["eps_rms_m"] <= 0.05
    assert refined["improvement_rel"] >= 0.0
    assert json.loads((one_worker.dir / "refined.json").read_text()) == refined
    assert {p.name: p.read_bytes() for p in one_worker.parts()} == results_before  # never into results/


def test_a_worker_that_dies_fails_only_its_own_run(tmp_path):
    """The pool breaks when a worker dies; the runs in flight are rerun alone, so only the run
    that killed its worker is recorded as failed and every other run is done exactly once."""
    from sandsteer.sweep.executors.local import PoolWorker, run_pool
    from sandsteer.sweep.space import PARAMETERS
    from sandsteer.sweep.store import SweepStore
    from tests.sweep import dying_worker

    config = SweepConfig(0.6, samples=12, rover=ROVER, duration_s=2.0)
    design = config.design()
    store = SweepStore.create_or_resume(tmp_path / "dying", config.identity(), design)
    values = design[list(PARAMETERS)].to_numpy()
    pending = [(int(i), tuple(values[i])) for i in design["run_id"]]
    batches = [pending[i:i + 3] for i in range(0, 12, 3)]  # the deadly run shares a batch
    run_pool(config.identity(), store, batches, 2, worker=PoolWorker(dying_worker.init, dying_worker.batch))
    frame = store.results()
    assert frame["run_id"].tolist() == list(range(12))
    dead = frame.set_index("run_id").loc[dying_worker.DEADLY_RUN]
    assert dead["status"] == "failed: the worker process running it died"
    others = frame[frame["run_id"] != dying_worker.DEADLY_RUN]
    assert (others["status"] == "ok").all() and (others["eps_rms_m"] == others["run_id"]).all()


def test_a_pool_worker_sets_one_blas_thread_before_numpy_loads(monkeypatch):
    """A pool process, started as run_pool starts them, has lifeline.ONE_THREAD in its
    environment before anything imports NumPy (which reads it once, when it loads its BLAS),
    whatever the parent's environment says."""
    import concurrent.futures as cf
    import multiprocessing

    from sandsteer.sweep import lifeline
    from tests.sweep import one_thread_worker

    names = sorted(lifeline.ONE_THREAD)
    initargs = (os.getpid(), f"{one_thread_worker.__name__}:init", names)
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "4")  # a parent's own setting does not reach the workers
    with cf.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"), initializer=lifeline.start,
                                initargs=initargs) as pool:
        seen = pool.submit(one_thread_worker.seen).result()
    assert seen == {"numpy_loaded": False, "environ": {name: "1" for name in names}}


def test_ctrl_c_in_one_process_keeps_the_runs_already_done(tmp_path, monkeypatch):
    config = SweepConfig(0.6, samples=64, rover=ROVER, duration_s=0.5)
    real = RunContext.run

    def interrupted(self, run_id, params):
        if run_id == 5:
            raise KeyboardInterrupt
        return real(self, run_id, params)

    monkeypatch.setattr(RunContext, "run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(config, tmp_path / "c", workers=1, progress=False)
    assert SweepStore.open(tmp_path / "c").done_ids() == {0, 1, 2, 3, 4}


def _session_processes(sid):
    """Pids of the live (not zombie) processes in session ``sid``, from /proc."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as file:
                fields = file.read().rsplit(")", 1)[1].split()
        except OSError:
            continue  # gone meanwhile
        if fields[0] != "Z" and int(fields[3]) == sid:
            pids.append(int(entry))
    return pids


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_killed_in_their_start_up_leave_with_their_parent(tmp_path):
    """A parent killed outright (SIGKILL) while its spawned workers still import sandsteer
    leaves no worker behind: each notices the dead parent, however far its start-up got."""
    out = tmp_path / "orphans"
    cmd = [sys.executable, "-m", "sandsteer", "optimize", *CLI_SMALL, "--workers", "2", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and len(_session_processes(proc.pid)) < 3:
            time.sleep(0.01)  # the parent and its first spawned processes (they import for seconds)
        assert len(_session_processes(proc.pid)) >= 3, "no worker started"
        proc.kill()
        proc.wait()
        deadline = time.time() + 10
        while time.time() < deadline and _session_processes(proc.pid):
            time.sleep(0.1)
        assert _session_processes(proc.pid) == [], "workers outlived their killed parent"
    finally:
        for pid in _session_processes(proc.pid):
            os.kill(pid, signal.SIGKILL)


def test_a_selection_without_figures_removes_the_figures_of_an_earlier_one(one_worker, tmp_path):
    copy = tmp_path / "sweep"
    shutil.copytree(one_worker.dir, copy)
    store = SweepStore.open(copy)
    write_selection(store, 0.05, allow_incomplete=True, figures=True, optimum=False)
    assert all((copy / name).stat().st_size > 0 for name in SWEEP_FIGURES)
    write_selection(store, 0.05, allow_incomplete=True, figures=False, optimum=False)
    assert not any((copy / name).exists() for name in SWEEP_FIGURES)
    assert json.loads((copy / "best.json").read_text())["run_id"] is not None
