"""Selection (Algorithm 2), the Pareto front and the FS-vs-DS comparison (SPEC §7).

Hand-made results tables whose optimum is known by construction: ties broken by eps_RMS then
run_id, runs that are failed, pruned, incomplete or without an energy never chosen; the front
against a brute-force O(n^2) dominance check on random tables with many repeated values.
"""

import json
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sandsteer.errors import InputError
from sandsteer.optimize import figures as plots
from sandsteer.optimize.compare import comparison_rows, comparison_table
from sandsteer.optimize.pareto import pareto_front
from sandsteer.optimize.select import (
    OBJECTIVES,
    RUN_KEYS,
    Selection,
    best_record,
    feasible_runs,
    no_feasible_message,
    select,
    study_table,
)
from sandsteer.sweep.space import PARAMETERS

PROPERTY = settings(max_examples=60, deadline=None)
BEST_JSON_KEYS = {"run_id", "steer_deg", "rpm", "ratios", "eps_rms_m", "eps_rms_rel", "e_dist_J_per_m",
                  "e_dist_elec_J_per_m", "e_dist_mech_J_per_m", "objective", "feasible_runs", "total_runs",
                  "eps_acc_m", "radius_m", "allow_incomplete"}


def run(run_id, eps_rms_m, elec, mech=None, status="ok", completed=True, radius_m=0.6,
        steer=(7.0, 12.0), ratios=(1.2, 0.8, 1.2)):
    """One results row; mech energy defaults to a twentieth of the electrical."""
    return {
        "run_id": run_id, "steer_fl_deg": steer[0], "steer_fr_deg": steer[1],
        "ratio_fr": ratios[0], "ratio_rl": ratios[1], "ratio_rr": ratios[2],
        "status": status, "completed": completed,
        "eps_rms_m": eps_rms_m, "eps_rms_rel": eps_rms_m / radius_m,
        "e_dist_elec_J_per_m": elec, "e_dist_mech_J_per_m": elec / 20.0 if mech is None else mech,
        "distance_m": 0.94, "sim_time_s": 30.0, "wall_time_s": 2.0,
    }


def table(*rows):
    frame = pd.DataFrame(list(rows))
    return frame.astype({"run_id": "int64", "completed": bool, "eps_rms_m": float, "eps_rms_rel": float,
                         "e_dist_elec_J_per_m": float, "e_dist_mech_J_per_m": float})


# --- Algorithm 2 -------------------------------------------------------------------------------


def test_lowest_energy_within_the_threshold_wins():
    results = table(run(0, 0.020, 200.0), run(1, 0.010, 190.0), run(2, 0.040, 100.0), run(3, 0.029, 185.0))
    sel = select(results, 0.030)
    assert sel.best["run_id"] == 3  # run 2 is cheaper but 40 mm off
    assert list(sel.feasible["run_id"]) == [3, 1, 0]
    assert sel.total_runs == 4 and sel.objective == "elec" and sel.eps_acc_m == 0.030
    # the optimum's row comes back as plain Python values
    assert type(sel.best["run_id"]) is int and type(sel.best["e_dist_elec_J_per_m"]) is float
    assert sel.best["completed"] is True and sel.best["status"] == "ok"
    assert sel.most_accurate["run_id"] == 1


def test_threshold_is_inclusive():
    results = table(run(0, 0.030, 150.0), run(1, 0.010, 190.0))
    assert select(results, 0.030).best["run_id"] == 0
    assert select(results, np.nextafter(0.030, 0.0)).best["run_id"] == 1


def test_equal_energy_goes_to_the_more_accurate_then_to_the_lower_run_id():
    results = table(run(5, 0.020, 150.0), run(3, 0.010, 150.0), run(9, 0.010, 150.0), run(1, 0.025, 150.0),
                    run(7, 0.001, 150.5))
    sel = select(results, 0.030)
    assert sel.best["run_id"] == 3
    assert list(sel.feasible["run_id"]) == [3, 9, 5, 1, 7]
    # row order does not change the choice
    for seed in range(5):
        shuffled = results.sample(frac=1.0, random_state=seed)
        assert list(select(shuffled, 0.030).feasible["run_id"]) == [3, 9, 5, 1, 7]


def test_failed_pruned_and_undefined_runs_are_never_selected():
    results = table(run(0, 0.005, 10.0, status="failed: sunk"), run(1, 0.005, 20.0, status="pruned"),
                    run(2, 0.005, math.nan), run(3, math.nan, 30.0), run(4, 0.005, math.inf),
                    run(5, 0.020, 300.0))
    sel = select(results, 0.030)
    assert sel.best["run_id"] == 5
    assert list(sel.feasible["run_id"]) == [5]
    # the most accurate ok run is the one with the undefined energy, not the failed ones
    assert sel.most_accurate["run_id"] == 2
    assert sel.most_accurate["e_dist_elec_J_per_m"] is None


def test_incomplete_runs_are_excluded_unless_allowed():
    results = table(run(0, 0.002, 50.0, completed=False), run(1, 0.020, 180.0))
    assert select(results, 0.030).best["run_id"] == 1
    sel = select(results, 0.030, allow_incomplete=True)
    assert sel.best["run_id"] == 0 and sel.allow_incomplete is True
    assert list(feasible_runs(results, 0.030)["run_id"]) == [1]
    assert list(feasible_runs(results, 0.030, allow_incomplete=True)["run_id"]) == [0, 1]
    # a missing completion flag counts as not completed
    loose = results.astype({"completed": object})
    loose.loc[1, "completed"] = None
    assert select(loose, 0.030).best is None


def test_mech_objective_ranks_by_mechanical_energy():
    results = table(run(0, 0.010, 180.0, mech=12.0), run(1, 0.010, 190.0, mech=8.0),
                    run(2, 0.010, 170.0, mech=math.nan))
    assert select(results, 0.030).best["run_id"] == 2
    sel = select(results, 0.030, objective="mech")
    assert sel.best["run_id"] == 1 and list(sel.feasible["run_id"]) == [1, 0]
    assert best_record(sel)["e_dist_J_per_m"] == 8.0


def test_empty_feasible_set_names_the_most_accurate_run():
    results = table(*(run(i, 0.050 + 0.001 * i, 100.0) for i in range(20)), run(17, 0.0412, 150.0, completed=False),
                    run(30, 0.001, 1.0, status="failed: domain"))
    sel = select(results, 0.030)
    assert sel.best is None and len(sel.feasible) == 0
    assert list(sel.feasible.columns) == list(results.columns)
    assert sel.most_accurate["run_id"] == 17
    assert no_feasible_message(sel) == (
        "no feasible run: none of 22 runs has eps_RMS <= 30.0 mm (completed, status ok); "
        "the most accurate has eps_RMS 41.2 mm (run 17, not completed)")
    sel = select(results, 0.040, allow_incomplete=True)
    assert no_feasible_message(sel) == (
        "no feasible run: none of 22 runs has eps_RMS <= 40.0 mm (status ok); "
        "the most accurate has eps_RMS 41.2 mm (run 17)")


def test_message_explains_an_accurate_run_without_energy_and_no_ok_run():
    sel = select(table(run(4, 0.010, math.nan)), 0.030)
    assert no_feasible_message(sel).endswith("the most accurate has eps_RMS 10.0 mm (run 4, elec E_dist undefined)")
    sel = select(table(run(0, 0.01, 1.0, status="failed: sunk"), run(1, 0.01, 1.0, status="pruned")), 0.0005)
    assert sel.most_accurate is None
    assert no_feasible_message(sel) == (
        "no feasible run: none of 2 runs has eps_RMS <= 0.5 mm (completed, status ok); no run finished with status ok")
    with pytest.raises(ValueError, match="has a feasible run"):
        no_feasible_message(select(table(run(0, 0.01, 1.0)), 0.03))


def test_empty_table_selects_nothing():
    sel = select(table(run(0, 0.01, 1.0)).iloc[:0], 0.03)
    assert sel.best is None and sel.most_accurate is None and sel.total_runs == 0
    record = best_record(sel)
    assert record["feasible_runs"] == 0 and record["total_runs"] == 0


@pytest.mark.parametrize("eps_acc_m", [0.0, -0.01, math.nan, math.inf, "30", True, None])
def test_invalid_threshold_is_refused(eps_acc_m):
    results = table(run(0, 0.01, 1.0))
    with pytest.raises(InputError, match="eps_acc_m"):
        select(results, eps_acc_m)
    with pytest.raises(InputError, match="eps_acc_m"):
        feasible_runs(results, eps_acc_m)


def test_unknown_objective_and_missing_columns_are_refused():
    results = table(run(0, 0.01, 1.0))
    with pytest.raises(InputError, match="unknown objective 'total'"):
        select(results, 0.03, objective="total")
    with pytest.raises(InputError, match="lacks column.*eps_rms_m.*e_dist_mech_J_per_m"):
        select(results.drop(columns=["eps_rms_m", "e_dist_mech_J_per_m"]), 0.03)
    with pytest.raises(InputError, match="DataFrame"):
        select([run(0, 0.01, 1.0)], 0.03)


def test_selection_is_frozen():
    sel = select(table(run(0, 0.01, 1.0)), 0.03)
    assert isinstance(sel, Selection)
    with pytest.raises(AttributeError):
        sel.best = None


# --- best.json ---------------------------------------------------------------------------------


def test_best_record_converts_ratios_to_wheel_speeds():
    results = table(run(0, 0.0387, 184.0, mech=9.5, steer=(7.0, 12.0), ratios=(1.2, 0.8, 1.2)),
                    run(1, 0.0100, 250.0))
    record = best_record(select(results, 0.040), ref_rpm=6.0, radius_m=0.6)
    assert set(record) == BEST_JSON_KEYS
    assert record["run_id"] == 0
    assert record["steer_deg"] == [7.0, 12.0]
    assert record["ratios"] == [1.2, 0.8, 1.2]
    assert record["rpm"] == pytest.approx([6.0, 7.2, 4.8, 7.2], rel=1e-15)  # SPEC §7, G3
    assert record["eps_rms_m"] == 0.0387 and record["eps_rms_rel"] == pytest.approx(0.0645)
    assert record["e_dist_J_per_m"] == 184.0 == record["e_dist_elec_J_per_m"]
    assert record["e_dist_mech_J_per_m"] == 9.5
    assert (record["objective"], record["feasible_runs"], record["total_runs"]) == ("elec", 2, 2)
    assert (record["eps_acc_m"], record["radius_m"], record["allow_incomplete"]) == (0.040, 0.6, False)
    assert json.loads(json.dumps(record, allow_nan=False)) == record
    # the ratios multiply the reference speed
    assert best_record(select(results, 0.040), ref_rpm=10.0)["rpm"] == pytest.approx([10.0, 12.0, 8.0, 12.0])


def test_best_record_without_a_feasible_run_is_null_and_valid_json():
    results = table(run(0, 0.05, 184.0), run(1, 0.06, math.nan, mech=math.nan))
    record = best_record(select(results, 0.03, objective="mech"))
    assert set(record) == BEST_JSON_KEYS
    assert all(record[k] is None for k in RUN_KEYS)
    assert (record["feasible_runs"], record["total_runs"], record["objective"], record["radius_m"]) == (0, 2, "mech", None)
    json.dumps(record, allow_nan=False)


def test_best_record_nulls_an_undefined_secondary_energy():
    record = best_record(select(table(run(0, 0.01, 184.0, mech=math.nan)), 0.03))
    assert record["e_dist_mech_J_per_m"] is None and record["e_dist_J_per_m"] == 184.0
    json.dumps(record, allow_nan=False)


@pytest.mark.parametrize("kwargs", [{"ref_rpm": 0.0}, {"ref_rpm": math.nan}, {"radius_m": -0.6}])
def test_best_record_refuses_bad_reference_speed_or_radius(kwargs):
    with pytest.raises(InputError, match=next(iter(kwargs))):
        best_record(select(table(run(0, 0.01, 1.0)), 0.03), **kwargs)


# --- the Pareto front --------------------------------------------------------------------------


def brute_force_front(results, objective, allow_incomplete):
    """run_ids of the non-dominated eligible runs, by the definition, in O(n^2)."""
    column = OBJECTIVES[objective]
    ok = results["status"].eq("ok") & np.isfinite(results["eps_rms_m"]) & np.isfinite(results[column])
    if not allow_incomplete:
        ok &= results["completed"]
    pts = results[ok]
    front = set()
    for i, a in pts.iterrows():
        dominated = any(
            b["eps_rms_m"] <= a["eps_rms_m"] and b[column] <= a[column]
            and (b["eps_rms_m"] < a["eps_rms_m"] or b[column] < a[column])
            for _, b in pts.iterrows())
        if not dominated:
            front.add(int(a["run_id"]))
    return front


def test_front_on_a_hand_case():
    results = table(run(0, 0.010, 200.0), run(1, 0.020, 150.0), run(2, 0.020, 160.0), run(3, 0.030, 150.0),
                    run(4, 0.040, 100.0), run(5, 0.005, 300.0, status="pruned"), run(6, 0.001, 50.0, completed=False),
                    run(7, 0.020, 150.0), run(8, 0.050, math.nan))
    front = pareto_front(results)
    # 2 and 3 are dominated by 1; 1 and 7 share a point, neither dominates the other: both kept
    assert list(front["run_id"]) == [0, 1, 7, 4]
    assert list(front["eps_rms_m"]) == sorted(front["eps_rms_m"])
    # the incomplete run 6 dominates everything once admitted
    assert list(pareto_front(results, allow_incomplete=True)["run_id"]) == [6]
    assert list(pareto_front(results, objective="mech")["run_id"]) == [0, 1, 7, 4]


values = st.sampled_from([0.001, 0.002, 0.003, 0.004, math.nan])
random_run = st.tuples(values, values, values, st.sampled_from(["ok", "ok", "ok", "pruned", "failed: sunk"]),
                       st.booleans())


@PROPERTY
@given(st.lists(random_run, max_size=40), st.sampled_from(sorted(OBJECTIVES)), st.booleans())
def test_front_matches_the_brute_force_definition(runs, objective, allow_incomplete):
    rows = [run(i, eps, 1e5 * elec, mech=1e4 * mech, status=status, completed=done)
            for i, (eps, elec, mech, status, done) in enumerate(runs)]
    results = table(*rows) if rows else table(run(0, 0.01, 1.0)).iloc[:0]
    front = pareto_front(results, objective, allow_incomplete)
    assert set(front["run_id"]) == brute_force_front(results, objective, allow_incomplete)
    assert len(set(front["run_id"])) == len(front)
    eps = front["eps_rms_m"].to_numpy()
    energy = front[OBJECTIVES[objective]].to_numpy()
    assert np.all(np.diff(eps) >= 0) and np.all(np.diff(energy) <= 0)
    # the optimum at any threshold lies on the front
    for eps_acc_m in (0.0015, 0.0035, 1.0):
        best = select(results, eps_acc_m, objective, allow_incomplete).best
        if best is not None:
            assert best["run_id"] in set(front["run_id"])


# --- tables ------------------------------------------------------------------------------------


def test_study_table_from_records_and_rows():
    results = table(run(3, 0.0387, 184.0, mech=9.5))
    sel = select(results, 0.04)
    record = dict(best_record(sel, radius_m=0.6), label="G3 FS")
    empty = dict(best_record(select(results, 0.01), radius_m=0.6), label="none")
    text = study_table([record, empty])
    lines = text.strip().split("\n")
    assert lines[0] == ("| label | R [m] | steering FL [deg] | steering FR [deg] | FL [RPM] | FR [RPM] | RL [RPM] | "
                        "RR [RPM] | eps_RMS [mm] | eps_RMS/R [%] | E_dist elec [J/m] | E_dist mech [J/m] |")
    assert lines[2] == "| G3 FS | 0.60 | 7.0 | 12.0 | 6.00 | 7.20 | 4.80 | 7.20 | 38.7 | 6.45 | 184.0 | 9.50 |"
    assert lines[3] == "| none | 0.60 | " + " | ".join(["n/a"] * 10) + " |"
    # a raw results row gives the same numbers, its speeds from ref_rpm, no label or radius column
    assert study_table([sel.best]).strip().split("\n")[2] == "| 7.0 | 12.0 | 6.00 | 7.20 | 4.80 | 7.20 | 38.7 | 6.45 | 184.0 | 9.50 |"
    assert "| 12.00 | 14.40 | 9.60 | 14.40 |" in study_table([sel.best], ref_rpm=12.0)


def record_for(radius_m, strategy, eps_rms_m, elec, objective="elec"):
    steer = (7.0, 12.0) if strategy == "fs" else (0.0, 0.0)
    sel = select(table(run(1 if strategy == "fs" else 2, eps_rms_m, elec, radius_m=radius_m, steer=steer)),
                 0.05, objective)
    return best_record(sel, radius_m=radius_m)


def test_comparison_saving_on_a_hand_case():
    pairs = [(0.45, record_for(0.45, "fs", 0.02, 150.0), record_for(0.45, "ds", 0.03, 200.0)),
             (0.9, record_for(0.9, "fs", 0.02, 150.0), record_for(0.9, "ds", 0.09, 200.0))]  # DS infeasible
    rows = comparison_rows(pairs)
    assert [(r["radius_m"], r["strategy"]) for r in rows] == [(0.45, "fs"), (0.45, "ds"), (0.9, "fs"), (0.9, "ds")]
    assert rows[0]["saving_rel"] == pytest.approx(0.25)  # (200 - 150) / 200
    assert rows[1]["saving_rel"] is None
    assert rows[2]["saving_rel"] is None and rows[3]["run_id"] is None and rows[3]["e_dist_J_per_m"] is None
    assert rows[0]["rpm"] == pytest.approx([6.0, 7.2, 4.8, 7.2]) and rows[1]["steer_deg"] == [0.0, 0.0]
    assert (rows[0]["feasible_runs"], rows[0]["total_runs"], rows[0]["objective"]) == (1, 1, "elec")
    json.dumps(rows, allow_nan=False)

    text, frame = comparison_table(rows)
    lines = text.strip().split("\n")
    assert len(lines) == 6
    assert lines[2] == "| 0.45 | FS | 1 | 7.0/12.0 | 6.00, 7.20, 4.80, 7.20 | 20.0 | 4.44 | 150.0 | elec | 1/1 | 25.0 |"
    assert lines[5] == "| 0.90 | DS | n/a | n/a | n/a | n/a | n/a | n/a | elec | 0/1 |  |"
    assert list(frame["strategy"]) == ["fs", "ds", "fs", "ds"]
    assert frame.loc[0, "saving_rel"] == pytest.approx(0.25) and math.isnan(frame.loc[2, "saving_rel"])
    assert frame.loc[0, "rpm_fr"] == pytest.approx(7.2) and frame["run_id"].isna().tolist() == [False, False, False, True]
    # a FS that uses more energy than DS shows a negative saving
    worse = comparison_rows([(0.6, record_for(0.6, "fs", 0.02, 220.0), record_for(0.6, "ds", 0.02, 200.0))])
    assert worse[0]["saving_rel"] == pytest.approx(-0.1)


def test_comparison_refuses_mixed_objectives_and_misfiled_radii():
    fs, ds = record_for(0.6, "fs", 0.02, 150.0), record_for(0.6, "ds", 0.02, 200.0, objective="mech")
    with pytest.raises(InputError, match="same objective"):
        comparison_rows([(0.6, fs, ds)])
    with pytest.raises(InputError, match="R = 0.6 m, listed under R = 0.9 m"):
        comparison_rows([(0.9, fs, record_for(0.6, "ds", 0.02, 200.0))])


# --- figures -----------------------------------------------------------------------------------


@pytest.fixture
def close_figures(monkeypatch):
    """The figures are made without pyplot and choose no backend (a notebook's stays as it was):
    none is left open in pyplot, and matplotlib.use is never called."""
    import matplotlib
    import matplotlib.pyplot as plt

    def use(*args, **kwargs):
        raise AssertionError("a figure function chose a Matplotlib backend")

    monkeypatch.setattr(matplotlib, "use", use)
    yield
    assert plt.get_fignums() == []


def sweep_table(n, seed=0):
    rng = np.random.default_rng(seed)
    rows = [run(i, float(rng.uniform(0.005, 0.06)), float(rng.uniform(100.0, 300.0)),
                status=["ok", "pruned", "failed: sunk"][i % 3 if i % 5 == 0 else 0], completed=bool(i % 4),
                steer=tuple(rng.uniform(0, 15, 2)), ratios=tuple(rng.uniform(0, 1.5, 3))) for i in range(n)]
    rows[1]["e_dist_elec_J_per_m"] = math.nan
    return table(*rows)


@pytest.mark.usefixtures("close_figures")
@pytest.mark.parametrize("eps_acc_m", [0.03, 0.001])  # the second leaves nothing feasible
def test_sweep_scatter_draws_the_runs_threshold_optimum_and_front(eps_acc_m):
    results = sweep_table(60)
    sel = select(results, eps_acc_m)
    front = pareto_front(results)
    fig = plots.sweep_scatter(results, sel, front, eps_acc_m)
    ax = fig.axes[0]
    ok_points, feasible_points = ax.collections[0].get_offsets(), ax.collections[1].get_offsets()
    ok = results[results["status"].eq("ok") & results["completed"] & np.isfinite(results["e_dist_elec_J_per_m"])]
    assert len(ok_points) == len(ok)  # completed status-ok runs; the incomplete have their own mark
    assert len(feasible_points) == len(sel.feasible)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert f"eps_acc = {1e3 * eps_acc_m:g} mm" in labels
    assert "Pareto front" in labels
    assert (sel.best is not None) == (eps_acc_m == 0.03)
    assert any(label.startswith("optimum") for label in labels) == (sel.best is not None)
    if sel.best is not None:
        star = next(line for line in ax.lines if line.get_marker() == "*")
        assert tuple(star.get_xydata()[0]) == pytest.approx((1e3 * sel.best["eps_rms_m"], sel.best["e_dist_elec_J_per_m"]))


@pytest.mark.usefixtures("close_figures")
def test_sweep_scatter_copes_with_an_empty_and_a_single_run_table():
    single = table(run(0, 0.01, 150.0))
    for results in (single.iloc[:0], single, table(run(0, math.nan, math.nan))):
        fig = plots.sweep_scatter(results, select(results, 0.03), pareto_front(results), 0.03)
        assert len(fig.axes) == 1
        assert len(fig.axes[0].collections[1].get_offsets()) == (1 if results is single else 0)


@pytest.mark.usefixtures("close_figures")
@pytest.mark.parametrize("n", [0, 1, 40])
def test_parameter_panels_show_each_parameter_against_both_metrics(n):
    results = sweep_table(n) if n > 1 else table(run(0, 0.01, 150.0)).iloc[:n]
    fig = plots.parameter_panels(results, objective="mech")
    assert len(fig.axes) == 10
    ok = results[results["status"].eq("ok")]
    for j, name in enumerate(PARAMETERS):
        top, bottom = fig.axes[j], fig.axes[5 + j]
        np.testing.assert_allclose(top.collections[0].get_offsets()[:, 0], ok[name])
        np.testing.assert_allclose(top.collections[0].get_offsets()[:, 1], 1e3 * ok["eps_rms_m"])
        np.testing.assert_allclose(bottom.collections[0].get_offsets()[:, 1], ok["e_dist_mech_J_per_m"])
    assert fig.axes[5].get_ylabel() == "E_dist, mech [J/m]"


@pytest.mark.usefixtures("close_figures")
def test_parameter_panels_draw_into_given_axes_and_refuse_the_wrong_number():
    from matplotlib.figure import Figure

    fig = Figure()
    axes = fig.subplots(2, 5)
    assert plots.parameter_panels(sweep_table(10), ax=axes) is fig
    with pytest.raises(ValueError, match="expected 10 axes"):
        plots.parameter_panels(sweep_table(10), ax=axes[0])


@pytest.mark.usefixtures("close_figures")
def test_comparison_figure_bars_and_savings():
    rows = comparison_rows([(0.45, record_for(0.45, "fs", 0.02, 150.0), record_for(0.45, "ds", 0.03, 200.0)),
                            (0.9, record_for(0.9, "fs", 0.02, 150.0), record_for(0.9, "ds", 0.09, 200.0))])
    ax = plots.comparison_figure(rows).axes[0]
    assert sorted(p.get_height() for p in ax.patches) == [150.0, 150.0, 200.0]
    texts = [t.get_text() for t in ax.texts]
    assert "saving 25.0 %" in texts and "saving n/a" in texts and "DS: none" in texts
    assert [t.get_text() for t in ax.get_xticklabels()] == ["R = 0.45 m", "R = 0.9 m"]
    empty = plots.comparison_figure([])
    assert len(empty.axes[0].patches) == 0


# --- figures of small sweeps: nothing clipped, nothing invisible --------------------------------


def _texts_inside_axes(ax):
    """Every text drawn in ``ax`` lies inside its box (in display pixels), none overlapping."""
    ax.figure.canvas.draw()
    renderer = ax.figure.canvas.get_renderer()
    box = ax.get_window_extent(renderer)
    extents = [(t.get_text(), t.get_window_extent(renderer)) for t in ax.texts if t.get_text()]
    for text, e in extents:
        assert box.x0 <= e.x0 and e.x1 <= box.x1 and box.y0 <= e.y0 and e.y1 <= box.y1, text
    for a, (ta, ea) in enumerate(extents):
        for tb, eb in extents[a + 1:]:
            assert not ea.overlaps(eb), (ta, tb)
    return [t for t, _ in extents]


@pytest.mark.usefixtures("close_figures")
def test_comparison_figure_with_no_feasible_run_has_no_energy_axis_and_its_texts_inside():
    none = best_record(select(table(run(1, 0.5, 150.0)), 0.05), radius_m=0.6)
    ax = plots.comparison_figure(comparison_rows([(0.6, none, dict(none))])).axes[0]
    texts = _texts_inside_axes(ax)
    assert "FS: none" in texts and "DS: none" in texts and "saving n/a" in texts
    assert any("no feasible run" in t for t in texts)
    assert len(ax.patches) == 0 and list(ax.get_yticks()) == [] and ax.get_ylabel() == ""


@pytest.mark.usefixtures("close_figures")
def test_comparison_figure_of_one_radius_with_one_bar_keeps_its_texts_inside():
    fs = record_for(0.6, "fs", 0.02, 150.0)
    ds = record_for(0.6, "ds", 0.09, 200.0)  # infeasible at 0.05 m
    ax = plots.comparison_figure(comparison_rows([(0.6, fs, ds)])).axes[0]
    texts = _texts_inside_axes(ax)
    assert "DS: none" in texts and "saving n/a" in texts
    assert [p.get_height() for p in ax.patches] == [150.0]
    assert ax.get_ylim() == pytest.approx((0.0, 1.15 * 150.0))
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["FS"]


@pytest.mark.usefixtures("close_figures")
def test_sweep_scatter_draws_pruned_runs_with_their_bound_and_marks_incomplete_runs():
    """A small pruned sweep (the README's first command, in miniature): 5 of 8 runs pruned at
    3 mm, one status-ok run that did not complete the sector, two feasible. Every run is drawn:
    the pruned at the part run's eps_RMS (at least the bound) with a legend entry stating the
    bound, the incomplete with its own mark and entry; the axes hold every point."""
    rows = [run(i, 0.003 + 0.0005 * i, 200.0 + 40 * i, status="pruned", completed=False) for i in range(5)]
    rows += [run(5, 0.0025, 500.0, completed=False), run(6, 0.002, 300.0), run(7, 0.001, 350.0)]
    results = table(*rows)
    sel = select(results, 0.003)
    fig = plots.sweep_scatter(results, sel, pareto_front(results), 0.003, prune_eps_m=0.003)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "pruned (5): eps_RMS > 3 mm, part run" in labels
    assert "status ok, did not complete (1)" in labels
    assert "status ok, completed (2)" in labels and "feasible (2)" in labels
    assert "eps_acc = 3 mm (the pruning bound)" in labels
    by_label = {c.get_label(): c for c in ax.collections}
    pruned = by_label["pruned (5): eps_RMS > 3 mm, part run"].get_offsets()
    np.testing.assert_allclose(np.asarray(pruned), [[1e3 * (0.003 + 0.0005 * i), 200.0 + 40 * i] for i in range(5)])
    assert (np.asarray(pruned)[:, 0] >= 3.0).all()
    assert 0.0 < by_label["pruned (5): eps_RMS > 3 mm, part run"].get_alpha() < 0.5  # faded
    incomplete = by_label["status ok, did not complete (1)"]
    np.testing.assert_allclose(np.asarray(incomplete.get_offsets()), [[2.5, 500.0]])
    assert incomplete.get_paths()[0] != by_label["status ok, completed (2)"].get_paths()[0]  # its own marker
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    assert x0 < 1.0 and x1 > 5.0 and y0 < 200.0 and y1 > 500.0


@pytest.mark.usefixtures("close_figures")
def test_sweep_scatter_of_an_all_pruned_sweep_is_not_empty():
    """Every run pruned (a small DS sweep): the axes span the pruned runs' energies, not the
    empty axes' +-0.04; with every run failed, the axes say there is nothing to draw."""
    results = table(*[run(i, 0.004 + 0.001 * i, 180.0 + 10 * i, status="pruned", completed=False) for i in range(4)])
    ax = plots.sweep_scatter(results, select(results, 0.003), pareto_front(results), 0.003, prune_eps_m=0.003).axes[0]
    y0, y1 = ax.get_ylim()
    assert y0 < 180.0 < 210.0 < y1 and y1 - y0 < 100.0
    failed = table(*[run(i, math.nan, math.nan, status="failed: sunk", completed=False) for i in range(3)])
    ax = plots.sweep_scatter(failed, select(failed, 0.003), pareto_front(failed), 0.003).axes[0]
    assert "no run to draw: 3 runs, 3 failed" in _texts_inside_axes(ax)


@pytest.mark.usefixtures("close_figures")
def test_parameter_panels_draw_the_pruned_runs_faded():
    results = sweep_table(40)
    pruned = results[results["status"].eq("pruned")]
    assert len(pruned)
    fig = plots.parameter_panels(results)
    for j, name in enumerate(PARAMETERS):
        faded = fig.axes[j].collections[1]
        np.testing.assert_allclose(faded.get_offsets()[:, 0], pruned[name])
        np.testing.assert_allclose(faded.get_offsets()[:, 1], 1e3 * pruned["eps_rms_m"])
        assert faded.get_alpha() < 0.5
