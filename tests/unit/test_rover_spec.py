"""The rover record (SPEC §1, §2): the default reproduces the study's robot, the steered wheel
centres follow the offset pivots, the TOML form round-trips and bad rover files are refused
with a message naming the file and the field."""

import math
from dataclasses import replace

import numpy as np
import pytest

from sandsteer.errors import InputError
from sandsteer.geometry.wheels import GrouserWheel, SmoothWheel, SpiralWheel
from sandsteer.rover.motor import MotorSpec
from sandsteer.rover.spec import WHEEL_NAMES, RoverSpec, load_rover

FL, FR, RL, RR = range(4)


# --- the default rover (SPEC §2) ---------------------------------------------------------------


def test_default_rover_is_the_study_robot():
    r = RoverSpec()
    assert WHEEL_NAMES == ("fl", "fr", "rl", "rr")
    assert r.mass_kg == 3.0
    assert (r.chassis_length_m, r.chassis_width_m, r.chassis_height_m) == (0.30, 0.20, 0.15)
    assert r.steer_limit_deg == 15.0
    assert isinstance(r.wheel, SpiralWheel)
    assert r.wheel_radius_m == pytest.approx(0.06)  # outer diameter 0.12 m
    assert r.wheel.width_m == pytest.approx(0.06)
    assert isinstance(r.motor, MotorSpec)
    assert r.motor == MotorSpec()
    assert r.motor.supply_voltage_V == 12.0
    assert r.yaw_inertia_kg_m2 is None  # computed, not given
    assert r.com_x_m < 0  # rearward: the rear wheels carry more load
    assert r.com_y_m == 0.0


def test_default_yaw_inertia_is_box_plus_wheel_point_masses():
    r = RoverSpec()
    m_w = r.wheel_mass_kg
    chassis = r.mass_kg - 4 * m_w
    box = chassis * (0.30**2 + 0.20**2) / 12.0
    # wheel centres relative to the CoM, by hand: axles at +-wheelbase/2 shifted by the CoM
    # offset, wheels at +-track/2 (zero steering puts the front centres at +-track/2 too)
    x_front = 0.5 * r.wheelbase_m - r.com_x_m
    x_rear = -0.5 * r.wheelbase_m - r.com_x_m
    y = 0.5 * r.track_m
    wheels = m_w * (2 * (x_front**2 + y**2) + 2 * (x_rear**2 + y**2))
    assert r.yaw_inertia == pytest.approx(box + wheels, rel=1e-12)
    # the box alone with the whole mass is SPEC §2's 0.0325 kg m^2; the wheels add to it
    assert r.mass_kg * (0.30**2 + 0.20**2) / 12.0 == pytest.approx(0.0325)
    assert r.yaw_inertia > box


def test_given_yaw_inertia_wins():
    assert RoverSpec(yaw_inertia_kg_m2=0.05).yaw_inertia == 0.05


# --- wheel centres (SPEC §1) -------------------------------------------------------------------


def test_wheel_centres_without_steering():
    r = RoverSpec()
    c = r.wheel_centres_m()
    assert c.shape == (4, 3)
    half_wb, half_tr = 0.5 * r.wheelbase_m, 0.5 * r.track_m
    expected = np.array([[half_wb, half_tr], [half_wb, -half_tr], [-half_wb, half_tr], [-half_wb, -half_tr]])
    expected = expected - [r.com_x_m, r.com_y_m]
    np.testing.assert_allclose(c[:, :2], expected, atol=1e-15)
    np.testing.assert_allclose(c[:, 2], -r.com_height_above_axles_m)
    np.testing.assert_array_equal(c, r.wheel_centres_m((0.0, 0.0)))


@pytest.mark.parametrize("delta_deg", [-15.0, 5.0, 7.0, 12.0, 15.0, 90.0])
def test_steering_moves_the_front_centres_on_circles_about_the_pivots(delta_deg):
    r = RoverSpec()
    d = r.pivot_offset_m
    delta = math.radians(delta_deg)
    straight = r.wheel_centres_m()
    pivots = r.pivots_m()
    # the pivots sit d inboard of the unsteered front centres; rear "pivots" are the centres
    np.testing.assert_allclose(pivots[FL], straight[FL] - [0, d, 0], atol=1e-15)
    np.testing.assert_allclose(pivots[FR], straight[FR] + [0, d, 0], atol=1e-15)
    np.testing.assert_allclose(pivots[2:], straight[2:], atol=1e-15)

    rz = np.array([[math.cos(delta), -math.sin(delta), 0], [math.sin(delta), math.cos(delta), 0], [0, 0, 1]])
    fl_only = r.wheel_centres_m((delta, 0.0))
    np.testing.assert_allclose(fl_only[FL], pivots[FL] + rz @ [0, d, 0], atol=1e-15)
    assert np.linalg.norm(fl_only[FL] - pivots[FL]) == pytest.approx(d)
    np.testing.assert_allclose(fl_only[FR], straight[FR], atol=1e-15)
    np.testing.assert_array_equal(fl_only[2:], straight[2:])

    fr_only = r.wheel_centres_m((0.0, delta))
    np.testing.assert_allclose(fr_only[FR], pivots[FR] + rz @ [0, -d, 0], atol=1e-15)
    assert np.linalg.norm(fr_only[FR] - pivots[FR]) == pytest.approx(d)
    np.testing.assert_allclose(fr_only[FL], straight[FL], atol=1e-15)
    np.testing.assert_array_equal(fr_only[2:], straight[2:])


def test_steering_left_swings_the_outboard_left_centre_back():
    r = RoverSpec()
    c = r.wheel_centres_m((math.radians(10.0), math.radians(10.0)))
    straight = r.wheel_centres_m()
    assert c[FL, 0] < straight[FL, 0]  # -d sin(delta)
    assert c[FR, 0] > straight[FR, 0]  # +d sin(delta)
    assert c[FL, 1] < straight[FL, 1] and c[FR, 1] > straight[FR, 1]  # both pulled toward the pivots


def test_zero_pivot_offset_keeps_centres_fixed():
    r = RoverSpec(pivot_offset_m=0.0)
    np.testing.assert_allclose(r.wheel_centres_m((0.2, 0.25)), r.wheel_centres_m(), atol=1e-15)


# --- TOML ------------------------------------------------------------------------------------


def write(tmp_path, text, name="rover.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


ROVERS = {
    "default": RoverSpec(),
    "smooth, given inertia, motor": RoverSpec(
        name="other rover", mass_kg=4.5, com_x_m=0.01, com_y_m=-0.005, yaw_inertia_kg_m2=0.061,
        wheel=SmoothWheel(radius_m=0.07, segment_mm=3.0),
        motor=MotorSpec(gear_ratio=100.0, base_load_W=2.0, source="bench test")),
    "grouser": RoverSpec(wheel=GrouserWheel(grousers=10), pivot_offset_m=0.0),
    "spiral not mirrored": RoverSpec(wheel=SpiralWheel(lugs=4, mirrored=False, twist_deg=-20.0, slices=8)),
    "quotes in name": RoverSpec(name='rover "B" \\ v2'),
}


@pytest.mark.parametrize("rover", ROVERS.values(), ids=ROVERS.keys())
def test_toml_round_trip(tmp_path, rover):
    path = write(tmp_path, rover.to_toml())
    loaded = load_rover(path)
    assert loaded == rover
    assert type(loaded.wheel) is type(rover.wheel)
    assert loaded.wheel == rover.wheel
    assert loaded.motor == rover.motor
    assert loaded.yaw_inertia == rover.yaw_inertia


def test_toml_marks_estimates_and_the_computed_inertia():
    text = RoverSpec().to_toml()
    assert "estimate" in text
    assert "# yaw_inertia_kg_m2 = (computed" in text
    assert "[wheel]" in text and 'type = "spiral"' in text and "[motor]" in text


def test_partial_toml_keeps_the_other_defaults(tmp_path):
    loaded = load_rover(write(tmp_path, "mass_kg = 4.2\n"))
    assert loaded == replace(RoverSpec(), mass_kg=4.2)
    assert loaded.wheel == SpiralWheel() and loaded.motor == MotorSpec()


def test_empty_toml_is_the_default(tmp_path):
    assert load_rover(write(tmp_path, "")) == RoverSpec()


def test_smooth_wheel_table(tmp_path):
    loaded = load_rover(write(tmp_path, '[wheel]\ntype = "smooth"\n'))
    assert isinstance(loaded.wheel, SmoothWheel)
    assert loaded.wheel == SmoothWheel()
    assert replace(loaded, wheel=SpiralWheel()) == RoverSpec()


def test_wheel_table_without_type_is_spiral(tmp_path):
    loaded = load_rover(write(tmp_path, "[wheel]\nsegment_mm = 4.0\nslices = 4\n"))
    assert loaded.wheel == SpiralWheel(segment_mm=4.0, slices=4)


def test_motor_table_overrides_one_field(tmp_path):
    loaded = load_rover(write(tmp_path, "[motor]\nbase_load_W = 2.5\n"))
    assert loaded.motor.base_load_W == 2.5
    default = MotorSpec()
    assert loaded.motor.params() == default.params()
    assert replace(loaded, motor=default) == RoverSpec()


BAD_ROVERS = {
    "unknown key": ("mass_kg = 3.0\nmass_g = 3000\n", "mass_g"),
    "negative mass": ("mass_kg = -1.0\n", "mass_kg"),
    "zero mass": ("mass_kg = 0\n", "mass_kg"),
    "text mass": ('mass_kg = "3"\n', "mass_kg"),
    "wheels heavier than the rover": ("wheel_mass_kg = 0.8\n", "wheel_mass_kg"),
    "pivot offset at half track": ("track_m = 0.2\npivot_offset_m = 0.1\n", "pivot_offset_m"),
    "pivot offset beyond half track": ("pivot_offset_m = 0.2\n", "pivot_offset_m"),
    "negative pivot offset": ("pivot_offset_m = -0.01\n", "pivot_offset_m"),
    "CoM ahead of the front axle": ("com_x_m = 0.2\n", "com_x_m"),
    "CoM beside the track": ("com_y_m = -0.2\n", "com_y_m"),
    "negative inertia": ("yaw_inertia_kg_m2 = -0.01\n", "yaw_inertia_kg_m2"),
    "invalid TOML": ("mass_kg = [3.0\n", "not valid TOML"),
    "unknown wheel type": ('[wheel]\ntype = "tank_track"\n', "tank_track"),
    "unknown wheel key": ("[wheel]\nlug_count = 6\n", "lug_count"),
    "wheel not a table": ("wheel = 3\n", "[wheel]"),
    "unknown motor key": ("[motor]\ngear_ratio = 100.0\nkv_rpm_per_V = 400\n", "kv_rpm_per_V"),
    "bad motor value": ("[motor]\ngearbox_efficiency = 1.5\n", "gearbox_efficiency"),
    "motor not a table": ("motor = 3\n", "[motor]"),
}


@pytest.mark.parametrize("text, fragment", BAD_ROVERS.values(), ids=BAD_ROVERS.keys())
def test_bad_rover_file_names_the_file_and_the_field(tmp_path, text, fragment):
    path = write(tmp_path, text, "bad_rover.toml")
    with pytest.raises(InputError) as info:
        load_rover(path)
    message = str(info.value)
    assert str(path) in message
    assert fragment in message
    assert "\n" not in message.strip()


def test_missing_rover_file(tmp_path):
    path = tmp_path / "no_such_rover.toml"
    with pytest.raises(InputError, match="no such file") as info:
        load_rover(path)
    assert str(path) in str(info.value)


def test_rover_file_not_utf8(tmp_path):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"mass_kg = 3.0\n\xff\xfe\n")
    with pytest.raises(InputError) as info:
        load_rover(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("kwargs", [
    {"mass_kg": float("nan")},
    {"track_m": float("inf")},
    {"wheel_mass_kg": 0.0},
    {"steer_limit_deg": 0.0},
    {"mass_kg": True},
])
def test_bad_constructor_values(kwargs):
    with pytest.raises(InputError, match=next(iter(kwargs))):
        RoverSpec(**kwargs)


@pytest.mark.parametrize(
    "table, fragment",
    [("type = [1]", "unknown wheel type"), ("segment_mm = -4.0", "segment_mm")],
)
def test_bad_wheel_table_names_the_file(tmp_path, table, fragment):
    path = write(tmp_path, f"[wheel]\n{table}\n")
    with pytest.raises(InputError, match=fragment) as info:
        load_rover(path)
    assert str(path) in str(info.value)


def test_printed_toml_loads_back_with_control_characters_in_the_name(tmp_path):
    rover = RoverSpec(name='line\nbreak "quoted" \\ tab\t')
    path = write(tmp_path, rover.to_toml())
    assert load_rover(path) == rover


def test_name_must_be_text():
    with pytest.raises(InputError, match="name"):
        RoverSpec(name=5)


def test_file_wheel_round_trips_through_toml_and_matches_the_generated_mesh(tmp_path):
    from sandsteer.geometry.io import FileWheel, export_stl

    generated = SmoothWheel(segment_mm=4.0)
    stl = tmp_path / "wheel.stl"
    export_stl(generated.mesh(), stl)
    rover = RoverSpec(wheel=FileWheel(str(stl)))
    loaded = load_rover(write(tmp_path, rover.to_toml()))
    assert loaded == rover
    assert loaded.wheel_radius_m == pytest.approx(generated.radius_m, rel=1e-6)
    assert np.allclose(loaded.wheel.mesh().centroids, generated.mesh().centroids, atol=1e-8)


def test_file_wheel_that_does_not_exist_is_refused_on_use(tmp_path):
    from sandsteer.geometry.io import FileWheel

    wheel = FileWheel(str(tmp_path / "missing.stl"))
    with pytest.raises(InputError, match="no such file"):
        wheel.mesh()


def test_a_nul_in_a_toml_path_is_an_input_error():
    """A path with a NUL (from a sweep file's rover = "...") raised a bare ValueError."""
    with pytest.raises(InputError, match="rover file .*cannot be read"):
        load_rover("r\x00.toml")
