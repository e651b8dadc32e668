"""The parameter space and its Sobol design (SPEC §7, Table I)."""

import numpy as np
import pytest

from sandsteer.errors import InputError
from sandsteer.sweep.space import PARAMETERS, TABLE_I, ParameterSpace, sobol_design


def test_design_covers_table_one_and_stays_inside():
    design = sobol_design(ParameterSpace(), 512, seed=0)
    assert list(design.columns) == ["run_id", *PARAMETERS]
    assert design["run_id"].tolist() == list(range(512))
    for name, (lo, hi) in TABLE_I.items():
        values = design[name].to_numpy()
        assert values.min() >= lo and values.max() <= hi
        # a low-discrepancy design fills every tenth of each range
        counts = np.histogram(values, bins=10, range=(lo, hi))[0]
        assert counts.min() >= 40, (name, counts)


def test_design_is_reproducible_from_the_seed():
    a = sobol_design(ParameterSpace(), 100, seed=7)
    b = sobol_design(ParameterSpace(), 100, seed=7)
    c = sobol_design(ParameterSpace(), 100, seed=8)
    assert a.equals(b)
    assert not np.allclose(a[list(PARAMETERS)], c[list(PARAMETERS)])


def test_any_n_is_the_first_n_points_of_the_next_power_of_two():
    # SPEC §7: draw the next power of two and keep the first N (no balance warning: pytest
    # turns warnings into errors)
    assert sobol_design(ParameterSpace(), 100, seed=3).equals(sobol_design(ParameterSpace(), 128, seed=3).head(100))


@pytest.mark.parametrize("strategy", ["fs", "ds"])
def test_a_longer_design_begins_with_the_shorter_one(strategy):
    """Growing a sweep is exact: the scrambling is fixed by the seed and the Sobol sequence is
    one sequence, so the first N points are the same whatever power of two is drawn."""
    space = ParameterSpace(strategy)
    longest = sobol_design(space, 1024, seed=5)
    for n in (1, 2, 5, 8, 9, 100, 512):
        assert sobol_design(space, n, seed=5).equals(longest.head(n)), n
    assert not sobol_design(space, 8, seed=6).equals(longest.head(8))


def test_differential_steering_has_zero_steering_and_a_three_dimensional_design():
    design = sobol_design(ParameterSpace("ds"), 64, seed=0)
    assert (design["steer_fl_deg"] == 0).all() and (design["steer_fr_deg"] == 0).all()
    for name in ("ratio_fr", "ratio_rl", "ratio_rr"):
        counts = np.histogram(design[name], bins=8, range=(0.0, 1.5))[0]
        assert (counts == 8).all()  # 64 Sobol points are balanced in every dimension


def test_overridden_and_fixed_ranges():
    space = ParameterSpace("fs", {"steer_fl_deg": (5.0, 5.0), "ratio_rl": (0.5, 1.0)})
    design = sobol_design(space, 32, seed=1)
    assert (design["steer_fl_deg"] == 5.0).all()
    assert design["ratio_rl"].between(0.5, 1.0).all()
    assert design["ratio_fr"].between(0.0, 1.5).all()
    # scale and unit are inverse on the free parameters
    values = design[list(PARAMETERS)].to_numpy()
    assert np.allclose(space.scale(space.unit(values))[:, 1:], values[:, 1:])


@pytest.mark.parametrize(("space", "match"), [
    (dict(ranges={"ratio_fr": (1.0, 0.5)}), "lower bound 1 above upper bound 0.5"),
    (dict(ranges={"ratio_rl": (-0.1, 1.0)}), "speed ratios cannot be negative"),
    (dict(ranges={"steer_fl_deg": (0.0, 20.0)}), "leaves 0-15 deg"),
    (dict(ranges={"steer_xx": (0.0, 1.0)}), "unknown parameter 'steer_xx'"),
    (dict(ranges={"ratio_fr": (0.0, float("nan"))}), "must be finite"),
    (dict(strategy="xs"), "unknown strategy"),
])
def test_bad_spaces_are_refused(space, match):
    with pytest.raises(InputError, match=match):
        ParameterSpace(**space)


def test_out_of_range_steering_can_be_allowed():
    space = ParameterSpace(ranges={"steer_fl_deg": (-5.0, 20.0)}, allow_out_of_range=True)
    assert space.ranges["steer_fl_deg"] == (-5.0, 20.0)


@pytest.mark.parametrize("samples", [0, -3, 2.5, True])
def test_samples_must_be_a_positive_whole_number(samples):
    with pytest.raises(InputError, match="--samples"):
        sobol_design(ParameterSpace(), samples)


def test_manifest_records_the_leading_ramp_and_quadrature():
    """A sweep records theta_0 through its medium's TOML and any quadrature but the centroid
    rule by name, the clipped default included; the sharp rule and the centroid rule are absent
    keys, as in manifests made before either was a choice (and the centroid rule the default), so
    those keep their hash and read back as what they ran."""
    import dataclasses

    from sandsteer.sweep.options import sweep_config
    from sandsteer.sweep.config import SweepConfig
    from sandsteer.sweep.store import config_hash
    from sandsteer.terrain.media import PRESETS

    sharp = SweepConfig(0.6, medium=dataclasses.replace(PRESETS["quartz_sand"], leading_ramp_deg=0.0),
                        quadrature="centroid")
    identity = sharp.identity()
    assert "quadrature" not in identity and "leading_ramp_deg" not in identity["medium_toml"]
    back = SweepConfig.from_identity(identity)
    assert back.medium.leading_ramp_deg == 0.0 and back.quadrature == "centroid"
    assert config_hash(back.identity()) == config_hash(identity)
    # the default is the clipped rule since issue 12 part 3, and is written
    assert SweepConfig(0.6).quadrature == "clipped" and SweepConfig(0.6).identity()["quadrature"] == "clipped"
    assert sweep_config({"radius": 0.6}).settings().quadrature == "clipped"
    ramped = sweep_config({"radius": 0.6, "leading_ramp_deg": 2.5, "quadrature": "clipped"})
    identity = ramped.identity()
    assert identity["quadrature"] == "clipped" and "leading_ramp_deg = 2.5" in identity["medium_toml"]
    back = SweepConfig.from_identity(identity)
    assert (back.medium.leading_ramp_deg, back.quadrature) == (2.5, "clipped")
    assert back.settings().quadrature == "clipped"
    with pytest.raises(InputError, match="unknown quadrature"):
        sweep_config({"radius": 0.6, "quadrature": "simpson"})


def test_manifest_without_the_steep_factor_reads_as_the_wheel_it_ran():
    """The spiral wheel's ``steep_factor`` is a parameter since issue 12; every wheel before it
    had 0.5. A manifest's rover TOML leaves the key out at 0.5, so the sweeps made before keep
    their text and hash, and a manifest without it reads as 0.5 whatever today's default; any
    other value is written and read back."""
    import dataclasses

    from sandsteer.geometry.wheels import SpiralWheel
    from sandsteer.rover.spec import RoverSpec
    from sandsteer.sweep.config import SweepConfig
    from sandsteer.sweep.store import config_hash

    # the [wheel] table of a manifest made before the parameter existed (main at 2a06994)
    before = ('[wheel]\ntype = "spiral"\ntip_radius_m = 0.06\nroot_radius_m = 0.039\nwidth_m = 0.06\nlugs = 6\n'
              'twist_deg = 30.0\nmirrored = true\nflank_fraction = 0.9\nsegment_mm = 1.25\nslices = 20\n'
              'side_factor = 3.0\n\n[motor]')
    old_wheel = SpiralWheel(segment_mm=1.25, slices=20, side_factor=3.0, steep_factor=0.5)
    old = SweepConfig(0.6, rover=RoverSpec(wheel=old_wheel))
    identity = old.identity()
    assert before in identity["rover_toml"]
    back = SweepConfig.from_identity(identity)
    assert back.rover.wheel == old_wheel
    assert config_hash(back.identity()) == config_hash(identity)
    coarse = SweepConfig(0.6, rover=RoverSpec(wheel=dataclasses.replace(old_wheel, steep_factor=1.6)))
    assert "steep_factor = 1.6" in coarse.identity()["rover_toml"]
    assert SweepConfig.from_identity(coarse.identity()).rover.wheel.steep_factor == 1.6
    # the rover TOML a user writes or prints keeps every key
    assert "steep_factor = 0.5" in old.rover.to_toml()


def test_a_sweep_of_the_defaults_before_the_lean_mesh_keeps_its_hash_and_runs():
    """A manifest of the defaults before issue 12 part 3 (23,240-triangle wheel, centroid rule)
    holds neither key: it reads back as that wheel and rule, not today's, and hashes as it did.
    The hash is the one main computed for SweepConfig(0.6).identity() at 2a06994; it moves only if
    another part of the identity changes (then re-take it from that code)."""
    from sandsteer.geometry.wheels import SpiralWheel
    from sandsteer.rover.spec import RoverSpec
    from sandsteer.sweep.config import SweepConfig
    from sandsteer.sweep.store import config_hash

    old = SweepConfig(0.6, rover=RoverSpec(wheel=SpiralWheel(segment_mm=1.25, slices=20, side_factor=3.0,
                                                             steep_factor=0.5)), quadrature="centroid",
                      jacobian_mesh="run")  # the probes of 2a06994, on the run's own mesh
    identity = old.identity()
    assert "quadrature" not in identity and "steep_factor" not in identity["rover_toml"]
    assert config_hash(identity) == "2bfb1b407bf69d8a9ef4d7a6eba1c6854629ea4c56f3e8c191dd6416ffeb72f7"
    back = SweepConfig.from_identity(identity)
    assert back.quadrature == "centroid" and back.settings().quadrature == "centroid"
    assert back.rover.wheel == SpiralWheel(segment_mm=1.25, slices=20, side_factor=3.0, steep_factor=0.5)
    assert back.rover.wheel.triangle_count() == 23_240
    new = SweepConfig(0.6)
    assert config_hash(new.identity()) != config_hash(identity)
    assert SweepConfig.from_identity(new.identity(), samples=new.samples) == new
