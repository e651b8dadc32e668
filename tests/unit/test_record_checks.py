"""The checks a command relies on live in the records it builds (issue 15, part 3): a library
user who builds the record gets the same refusal (InputError, one line) as the command line,
whose message only renames the field as the flag that gave it (tests/unit/test_cli.py)."""

import pickle

import pytest

from sandsteer.errors import InputError
from sandsteer.validate import OutOfRange, check_range


@pytest.fixture(scope="module")
def smooth():
    from sandsteer.force import PreparedWheel
    from sandsteer.geometry.wheels import WHEEL_TYPES

    return PreparedWheel.from_mesh(WHEEL_TYPES["smooth"]().mesh())


# --- the range check and its error ---------------------------------------------------------------


def test_a_range_refusal_names_the_field_and_the_range_and_can_be_said_as_a_flag():
    with pytest.raises(OutOfRange) as caught:
        check_range("wheel state", "sinkage_m", 0.2, 0.0, 0.12, "m", "the mesh's largest extent")
    exc = caught.value
    assert str(exc) == "wheel state: sinkage_m 0.2: outside 0-0.12 m (the mesh's largest extent)"
    assert exc.said_as("--sinkage-mm", 1e3, "mm") == "--sinkage-mm 200: outside 0-120 mm (the mesh's largest extent)"
    assert isinstance(exc, InputError)
    # rebuilt whole where it is raised in a worker process and unpickled in the parent
    again = pickle.loads(pickle.dumps(exc))
    assert str(again) == str(exc) and again.field == "sinkage_m"


def test_a_range_is_written_for_its_sign_and_its_open_ends():
    with pytest.raises(OutOfRange, match=r"^slip 2: outside -1 to 1$"):
        check_range("", "slip", 2.0, -1.0, 1.0)
    with pytest.raises(OutOfRange, match=r"^m: x 0: outside \(0, 5\] N$"):
        check_range("m", "x", 0.0, 0.0, 5.0, "N", open_ends=(True, False))
    with pytest.raises(OutOfRange, match=r"^m: x inf: outside 0-5$"):  # beyond every bound
        check_range("m", "x", float("inf"), 0.0, 5.0)
    with pytest.raises(InputError, match=r"^m: x must be a finite number, got nan$"):
        check_range("m", "x", float("nan"), 0.0, 5.0)
    with pytest.raises(InputError, match=r"^m: x must be a finite number, got True$"):
        check_range("m", "x", True, 0.0, 5.0)
    assert check_range("m", "x", 5, 0.0, 5.0) == 5.0


# --- force.WheelState (was cli _check_wheel_state) -------------------------------------------------


@pytest.mark.parametrize("make, field", [
    (lambda w, S: S.rolling(w, 0.008, 1e308, 0.2), "rpm"),
    (lambda w, S: S.rolling(w, 0.008, 6.0, 1.5), "slip"),
    (lambda w, S: S.rolling(w, 0.008, 6.0, -1.01), "slip"),
    (lambda w, S: S.from_sinkage(w, 1e300), "sinkage_m"),
    (lambda w, S: S.from_sinkage(w, -0.001), "sinkage_m"),
    (lambda w, S: S.from_sinkage(w, 0.008, 0.0, 1e3), "spin_rate_rad_s"),
    (lambda w, S: S.from_sinkage(w, 0.008, 0.0, 0.6, (0.0, 11.0, 0.0)), "velocity_m_s y"),
    (lambda w, S: S(0.0, 0.0, (0.0, 0.0, -1e308), 0.0), "velocity_m_s z"),
    (lambda w, S: S(0.0, 0.0, (0.0, 0.0, 0.0), -100.0), "spin_rate_rad_s"),
])
def test_a_wheel_state_out_of_range_is_refused_by_the_record(smooth, make, field):
    from sandsteer.force import WheelState

    with pytest.raises(OutOfRange, match=rf"^wheel state: {field} ") as caught:
        make(smooth, WheelState)
    assert caught.value.field == field


def test_a_wheel_state_at_the_limits_is_accepted_and_a_malformed_one_refused(smooth):
    from sandsteer.force import WheelState

    edge = WheelState.rolling(smooth, float(smooth.mesh.extents_m.max()), 600.0, -1.0)  # 600 RPM exactly
    assert edge.spin_rate_rad_s == pytest.approx(62.83185307179586)
    assert WheelState.from_sinkage(smooth, 0.0, 0.0, 0.0, (10.0, -10.0, 0.0)).velocity_m_s == (10.0, -10.0, 0.0)
    with pytest.raises(InputError, match="velocity_m_s needs three components"):
        WheelState(0.0, 0.0, (1.0, 2.0), 0.0)
    with pytest.raises(InputError, match="spin_rad must be a finite number"):
        WheelState(float("nan"))


# --- terrain.media.Medium (was the upper limit of --scale) ----------------------------------------


@pytest.mark.parametrize("model, field", [("drfm", "zeta_N_per_m3"), ("rft3d", "xi_n_N_per_m3")])
def test_a_media_scale_above_the_cap_is_refused_by_the_medium(model, field):
    from sandsteer.limits import MAX_SCALE_N_PER_M3
    from sandsteer.terrain.media import PRESETS, Medium

    sand = PRESETS["quartz_sand"]
    assert sand.with_scale(model, MAX_SCALE_N_PER_M3).scale(model) == MAX_SCALE_N_PER_M3
    with pytest.raises(OutOfRange, match=rf"^medium quartz_sand: {field} 1e\+300: outside \(0, 1e\+09\] N/m\^3$"):
        sand.with_scale(model, 1e300)
    with pytest.raises(OutOfRange, match=field):
        Medium("stiff", "a typo", **{"zeta_N_per_m3": 1e6, field: 2e9})


# --- rover.simulate.equilibrium_from_sinkage (was the --initial-sinkage-mm depth check) -----------


def test_a_measured_sinkage_beyond_the_wheel_radius_is_refused_before_anything_is_computed():
    from sandsteer.rover.simulate import equilibrium_from_sinkage
    from sandsteer.rover.spec import RoverSpec
    from sandsteer.terrain.media import PRESETS

    rover = RoverSpec()
    radius_m = rover.wheel_radius_m
    with pytest.raises(OutOfRange, match=r"^initial sinkage: RL ") as caught:  # no wheels needed to refuse it
        equilibrium_from_sinkage(rover, None, PRESETS["quartz_sand"], [0.01, 0.01, radius_m, 0.01])
    assert caught.value.field == "RL" and caught.value.open_ends == (False, True)
    assert caught.value.said_as("--initial-sinkage-mm RL", 1e3, "mm").startswith(
        f"--initial-sinkage-mm RL {radius_m * 1e3:g}: outside [0, {radius_m * 1e3:g}) mm")


# --- optimize.outputs.SelectionChoice (was cli _selection_options) --------------------------------


@pytest.mark.parametrize("kwargs, words", [
    ({"objective": "total"}, "unknown objective 'total' (choose from elec, mech)"),
    ({"refine_budget": 0}, "refine_budget (--refine-budget) must be a positive whole number, got 0"),
    ({"refine_budget": -5, "refine": True}, "must be a positive whole number, got -5"),
    ({"refine_budget": 2.5}, "must be a positive whole number, got 2.5"),
    ({"refine_budget": True}, "must be a positive whole number, got True"),
])
def test_a_bad_selection_choice_is_refused_by_the_record(kwargs, words):
    from sandsteer.optimize.outputs import SelectionChoice

    with pytest.raises(InputError) as caught:
        SelectionChoice(**kwargs)
    assert words in str(caught.value)


def test_a_selection_choice_gives_the_keywords_of_the_selection_and_is_frozen():
    from sandsteer.optimize.outputs import SelectionChoice

    choice = SelectionChoice(objective="mech", refine_budget=12)
    assert choice.keywords() == {"objective": "mech", "allow_incomplete": False, "figures": True, "refine_budget": 0}
    assert SelectionChoice(refine=True, refine_budget=12).keywords()["refine_budget"] == 12
    with pytest.raises(AttributeError):
        choice.objective = "elec"


# --- optimize.select (was select._check_positive) --------------------------------------------------


@pytest.mark.parametrize("value, words", [(0.0, "must be positive, got 0.0"), ("30", "must be a finite number")])
def test_the_selection_functions_check_with_the_one_validator(value, words):
    import pandas as pd

    from sandsteer.optimize.select import REQUIRED_COLUMNS, best_record, select, study_table

    empty = pd.DataFrame({c: [] for c in REQUIRED_COLUMNS})
    with pytest.raises(InputError, match=f"^eps_acc_m {words}"):
        select(empty, value)
    with pytest.raises(InputError, match=f"^ref_rpm {words}"):
        best_record(select(empty, 0.03), ref_rpm=value)
    with pytest.raises(InputError, match=f"^radius_m {words}"):
        study_table([], radius_m=value)


def test_the_command_says_a_measured_sinkage_out_of_range_as_its_flag(capsys):
    from sandsteer.cli import main

    from .cli_checks import assert_one_line_error

    code = main(["simulate", "--group", "G3", "--initial-sinkage-mm", "11", "11", "70", "12"])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err)
    assert "--initial-sinkage-mm RL 70: outside [0, 60) mm (the wheel radius)" in err
