"""Granular media (SPEC §4.4): named, cited presets, the two model scales, overrides and the
TOML form a medium is written and read in."""

import dataclasses
import math

import pytest

from sandsteer.errors import InputError
from sandsteer.kernels import stress
from sandsteer.terrain.media import (
    LI_GENERIC,
    LI_NAMES,
    PRESETS,
    Medium,
    li_drag_of_horizontal_plate,
    load_medium,
    medium_from_dict,
)

PRESET_NAMES = ("quartz_sand", "poppy_seeds_loose", "poppy_seeds_close", "glass_beads", "mojave_mars_simulant")
N_PER_CM3 = 1e6


def li_alpha_z(coefficients, beta, gamma):
    """Li's alpha_z(beta, gamma) (SPEC §4.1), written out here as the test's own reference."""
    a00, a10, b11, b01, bm11, *_ = coefficients
    return (a00 + a10 * math.cos(2 * beta) + b11 * math.sin(2 * beta + gamma) + b01 * math.sin(gamma)
            + bm11 * math.sin(-2 * beta + gamma))


def test_presets_exist_with_sources():
    assert set(PRESET_NAMES) <= set(PRESETS)
    for name, medium in PRESETS.items():
        assert medium.name == name
        assert isinstance(medium.source, str) and len(medium.source.strip()) > 40
        assert load_medium(name) is medium


@pytest.mark.parametrize("name, zeta_N_per_cm3", [
    ("quartz_sand", 1.0), ("glass_beads", 0.33), ("mojave_mars_simulant", 3.05),
    ("poppy_seeds_loose", 1.0), ("poppy_seeds_close", 1.0),
])
def test_drfm_scales_from_spec(name, zeta_N_per_cm3):
    assert PRESETS[name].zeta_N_per_m3 == pytest.approx(zeta_N_per_cm3 * N_PER_CM3, rel=1e-12)


def test_quartz_sand_defaults():
    quartz = PRESETS["quartz_sand"]
    assert quartz.xi_n == pytest.approx(1.31e6, rel=0.01)
    # xi_n = rho g (894 mu^3 - 386 mu^2 + 89 mu), SPEC §4.2b step 7
    mu = 0.55
    assert quartz.xi_n == pytest.approx(1650.0 * 9.81 * (894 * mu**3 - 386 * mu**2 + 89 * mu), rel=1e-12)
    assert (quartz.mu_internal, quartz.mu_surface, quartz.density_kg_per_m3, quartz.lambda_dynamic) == (
        0.55, 0.4, 1650.0, 1.0)
    assert quartz.scale("drfm") == 1e6 and quartz.scale("rft3d") == quartz.xi_n
    assert quartz.dynamic_coefficient() == pytest.approx(1650.0, rel=1e-12)


def test_generic_set_is_normalised_and_its_lateral_is_0136():
    assert li_alpha_z(LI_GENERIC, 0.0, math.pi / 2) == pytest.approx(1.0, abs=1e-12)
    assert li_drag_of_horizontal_plate(LI_GENERIC) == pytest.approx(0.136, abs=1e-12)
    for name in ("quartz_sand", "glass_beads", "mojave_mars_simulant"):
        assert PRESETS[name].lateral == pytest.approx(0.136, abs=1e-12)


def test_poppy_lateral_is_their_own_horizontal_plate_drag():
    loose = PRESETS["poppy_seeds_loose"]
    c11, c01, cm11 = (loose.li_coefficients[LI_NAMES.index(n)] for n in ("C11", "C01", "C-11"))
    assert loose.lateral == pytest.approx(c11 + c01 + cm11, abs=1e-12)
    assert loose.lateral == pytest.approx(0.031, abs=1e-12)


@pytest.mark.parametrize("name", ["poppy_seeds_loose", "poppy_seeds_close"])
def test_poppy_rft3d_scale_matches_the_drfm_plate_stress(name):
    """What the poppy presets' sources claim for their estimated mu_internal."""
    medium = PRESETS[name]
    plate = li_alpha_z(medium.li_coefficients, 0.0, math.pi / 2) * medium.zeta_N_per_m3
    assert medium.xi_n == pytest.approx(plate, rel=0.05)


def test_model_params_carry_the_medium():
    quartz = PRESETS["quartz_sand"]
    drfm = quartz.model_params("drfm")
    assert drfm[stress.DRFM_PARAM_ZETA] == 1e6
    assert drfm[stress.DRFM_PARAM_LATERAL] == pytest.approx(0.136, abs=1e-12)
    assert tuple(drfm[stress.DRFM_PARAM_LI:stress.DRFM_PARAM_RAMP]) == LI_GENERIC
    rft3d = quartz.model_params("rft3d")
    assert rft3d[stress.RFT3D_PARAM_XI] == quartz.xi_n
    assert rft3d[stress.RFT3D_PARAM_MU_SURF] == 0.4
    assert len(drfm) == stress.DRFM_PARAM_SIZE and len(rft3d) == stress.RFT3D_PARAM_SIZE
    # the leading ramp travels as 1/sin(theta_0) in the last slot of both; 0 is the sharp rule
    for params, slot in ((drfm, stress.DRFM_PARAM_RAMP), (rft3d, stress.RFT3D_PARAM_RAMP)):
        assert params[slot] == quartz.leading_ramp_inverse
    sharp = dataclasses.replace(quartz, leading_ramp_deg=0.0)
    assert sharp.model_params("drfm")[stress.DRFM_PARAM_RAMP] == 0.0
    ramp = dataclasses.replace(quartz, leading_ramp_deg=30.0)
    assert ramp.model_params("rft3d")[stress.RFT3D_PARAM_RAMP] == pytest.approx(2.0, rel=1e-15)
    with pytest.raises(InputError, match="unknown force model"):
        quartz.model_params("rft2d")


CUSTOM = dataclasses.replace(
    PRESETS["glass_beads"], name="custom", source='a "quoted" source \\ with\na second line\tand § in it',
    li_lateral=0.12, xi_n_N_per_m3=2.5e5, leading_ramp_deg=3.25,
)


@pytest.mark.parametrize("medium", [*PRESETS.values(), CUSTOM], ids=[*PRESETS, "custom"])
def test_toml_round_trip_is_exact(tmp_path, medium):
    path = tmp_path / f"{medium.name}.toml"
    path.write_text(medium.to_toml(), encoding="utf-8")
    assert load_medium(path) == medium


def test_toml_file_overrides_its_base(tmp_path):
    path = tmp_path / "denser.toml"
    path.write_text('base = "glass_beads"\nzeta_N_per_m3 = 2.0e6\n\n[li_coefficients]\n'
                    + "".join(f'"{n}" = {0.5 * c!r}\n' for n, c in zip(LI_NAMES, LI_GENERIC)))
    medium = load_medium(path)
    glass = PRESETS["glass_beads"]
    assert medium.zeta_N_per_m3 == 2.0e6
    assert medium.li_coefficients == tuple(0.5 * c for c in LI_GENERIC)
    assert (medium.density_kg_per_m3, medium.mu_internal) == (glass.density_kg_per_m3, glass.mu_internal)
    assert str(path) in medium.source
    assert load_medium(str(path)) == medium


def test_overrides_are_validated():
    quartz = PRESETS["quartz_sand"]
    assert quartz.with_overrides(zeta_N_per_m3=2e6).zeta_N_per_m3 == 2e6
    assert quartz.with_scale("rft3d", 3e6).xi_n == 3e6
    assert quartz.with_scale("drfm", 3e6).xi_n == quartz.xi_n
    with pytest.raises(InputError, match="zeta_N_per_m3 must be positive"):
        quartz.with_overrides(zeta_N_per_m3=-1.0)
    with pytest.raises(InputError, match="unknown field"):
        quartz.with_overrides(zeta=2e6)
    with pytest.raises(InputError, match="scale"):
        quartz.with_scale("drfm", 0.0)


@pytest.mark.parametrize("values, message", [
    ({"zeta_N_per_m3": -1e6}, "must be positive"),
    ({"zeta_N_per_m3": math.nan}, "finite"),
    ({"mu_surface": -0.1}, "must not be negative"),
    ({"density_kg_per_m3": "1650"}, "finite number"),
    ({"lambda_dynamic": True}, "finite number"),
    ({"xi_n_N_per_m3": 0.0}, "must be positive"),
    ({"li_lateral": -0.1}, "must not be negative"),
    ({"leading_ramp_deg": -1.0}, "must not be negative"),
    ({"leading_ramp_deg": 90.0}, r"leading_ramp_deg must lie in \[0, 90\)"),
    ({"leading_ramp_deg": math.nan}, "finite"),
    ({"li_coefficients": (0.1,) * 8}, "li_coefficients"),
    ({"li_coefficients": ("0.1",) * 9}, "li_coefficients"),
    ({"li_coefficients": (math.inf,) + (0.1,) * 8}, "li_coefficients"),
])
def test_invalid_fields_are_input_errors(values, message):
    with pytest.raises(InputError, match=message):
        dataclasses.replace(PRESETS["quartz_sand"], **values)


@pytest.mark.parametrize("data, message", [
    ({"zeta": 1e6}, "unknown key"),
    ({"base": "quicksand"}, "unknown base medium"),
    ({"base": ["quartz_sand"]}, "unknown base medium"),
    ({"li_coefficients": {"A00": 0.2}}, r"\[li_coefficients\] must give exactly"),
    ({"li_coefficients": dict.fromkeys(LI_NAMES, "x")}, "li_coefficients"),
    ({"zeta_N_per_m3": -2.0}, "must be positive"),
    ({"leading_ramp_deg": 95.0}, "leading_ramp_deg"),
])
def test_bad_medium_mappings_are_input_errors(data, message):
    with pytest.raises(InputError, match=message):
        medium_from_dict(data)


def test_medium_spec_errors(tmp_path):
    with pytest.raises(InputError, match="unknown medium"):
        load_medium("quicksand")
    with pytest.raises(InputError, match="no such file"):
        load_medium(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("zeta_N_per_m3 = \n")
    with pytest.raises(InputError, match="not valid TOML"):
        load_medium(bad)
    with pytest.raises(InputError, match="is a folder, not a file"):
        load_medium(tmp_path)


def test_medium_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PRESETS["quartz_sand"].zeta_N_per_m3 = 2e6
    assert isinstance(PRESETS["quartz_sand"], Medium)


def test_a_ramp_of_minus_zero_is_the_sharp_rule_in_the_toml_and_a_sweeps_hash():
    """-0.0 passes the range check (it equals 0): it is stored as +0.0, so the medium's TOML and
    a sweep manifest (which leaves the sharp rule's key out) read as the sharp rule's."""
    from sandsteer.sweep.config import SweepConfig

    quartz = PRESETS["quartz_sand"]
    minus = dataclasses.replace(quartz, leading_ramp_deg=-0.0)
    assert math.copysign(1.0, minus.leading_ramp_deg) == 1.0
    assert minus.to_toml() == dataclasses.replace(quartz, leading_ramp_deg=0.0).to_toml()
    assert SweepConfig(radius_m=0.6, samples=2, medium=minus).identity() == \
        SweepConfig(radius_m=0.6, samples=2, medium=dataclasses.replace(quartz, leading_ramp_deg=0.0)).identity()
