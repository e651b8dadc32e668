"""The NumPy reference (tests/reference/numpy_model.py) reproduces every worked value of SPEC 4.

If these fail, the reference itself is wrong, and the Numba-vs-reference tests mean nothing.
"""

import numpy as np
import pytest

from tests.reference import numpy_model as ref

ATOL = 1e-4  # the SPEC quotes its worked values to 3-4 decimals
C = 1.0 / np.sqrt(2.0)
PI = np.pi


# SPEC 4.1: generic set, zeta = 1, (beta, gamma) -> (alpha_x, alpha_z)
LI_WORKED = [
    ((0.0, PI / 2), (0.0, 1.000)),
    ((0.0, -PI / 2), (0.0, -0.250)),
    ((0.0, 0.0), (0.136, 0.375)),
    ((PI / 2, 0.0), (0.370, 0.037)),
    ((PI / 4, 0.0), (0.341, 0.363)),
    ((-PI / 4, 0.0), (0.165, 0.049)),
    ((PI / 4, PI / 2), (0.219, 0.564)),
]


@pytest.mark.parametrize(("beta_gamma", "expected"), LI_WORKED)
def test_li_alpha_worked_values(beta_gamma, expected):
    alpha_x, alpha_z = ref.li_alpha(*beta_gamma, ref.GENERIC_LI)
    assert alpha_x == pytest.approx(expected[0], abs=ATOL)
    assert alpha_z == pytest.approx(expected[1], abs=ATOL)


def test_generic_scale_is_vertical_plate_stress_and_lateral_default():
    # SPEC 4.1: alpha_z(0, pi/2) = 1 exactly defines zeta; 4.2a step 4: lateral 0.136.
    assert ref.li_alpha(0.0, PI / 2, ref.GENERIC_LI)[1] == pytest.approx(1.0, abs=1e-12)
    assert ref.li_alpha(0.0, 0.0, ref.GENERIC_LI)[0] == pytest.approx(0.136, abs=1e-12)


@pytest.mark.parametrize(
    "coeffs",
    [ref.GENERIC_LI, ref.POPPY_LOOSE_LI, ref.POPPY_CLOSE_LI],
    ids=["generic", "poppy_loose", "poppy_close"],
)
def test_li_alpha_symmetry_identities(coeffs):
    # SPEC 4.1: alpha_z(b, g) = alpha_z(-b, pi - g), alpha_x(b, g) = -alpha_x(-b, pi - g).
    rng = np.random.default_rng(20130322)
    beta = rng.uniform(-PI, PI, size=(40, 40))
    gamma = rng.uniform(-PI, PI, size=(40, 40))
    ax, az = ref.li_alpha(beta, gamma, coeffs)
    ax_m, az_m = ref.li_alpha(-beta, PI - gamma, coeffs)
    np.testing.assert_allclose(az, az_m, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ax, -ax_m, rtol=0, atol=1e-12)


# SPEC 4.2a: sigma / zeta for (n, v)
DRFM_WORKED = [
    ((0, 0, -1), (0, 0, -1), (0.0, 0.0, 1.000)),
    ((1, 0, 0), (1, 0, 0), (-0.370, 0.0, 0.037)),
    ((C, 0, -C), (1, 0, 0), (-0.341, 0.0, 0.363)),
    ((1, 0, 0), (np.sqrt(3) / 2, 0.5, 0), (-0.3314, -0.0809, 0.0331)),
]


@pytest.mark.parametrize("zeta", [1.0, 1.0e6])
@pytest.mark.parametrize(("n", "v", "expected"), DRFM_WORKED)
def test_drfm_worked_stresses(n, v, expected, zeta):
    sigma = ref.drfm_stress(np.array([n], float), np.array([v], float), zeta)
    assert sigma.shape == (1, 3)
    np.testing.assert_allclose(sigma[0] / zeta, expected, rtol=0, atol=ATOL)


def test_drfm_worked_stresses_vectorised():
    n = np.array([row[0] for row in DRFM_WORKED], float)
    v = np.array([row[1] for row in DRFM_WORKED], float)
    expected = np.array([row[2] for row in DRFM_WORKED], float)
    np.testing.assert_allclose(ref.drfm_stress(n, v, 1.0), expected, rtol=0, atol=ATOL)


# SPEC 4.2b: alpha / xi_n for (n, v), mu_surf = 0.4
RFT3D_WORKED = [
    ((0, 0, -1), (0, 0, -1), (0.0, 0.0, 0.8757)),
    ((1, 0, 0), (1, 0, 0), (-0.2295, 0.0, 0.0887)),  # vertical face: n_d = -n tie
    ((C, 0, -C), (1, 0, 0), (-0.3908, 0.0, 0.2795)),
    ((C, 0, C), (1, 0, 0), (-0.1545, 0.0, -0.0892)),
]


@pytest.mark.parametrize("xi_n", [1.0, 1.31e6])
@pytest.mark.parametrize(("n", "v", "expected"), RFT3D_WORKED)
def test_rft3d_worked_alphas(n, v, expected, xi_n):
    alpha = ref.rft3d_stress(np.array([n], float), np.array([v], float), xi_n, 0.4)
    assert alpha.shape == (1, 3)
    np.testing.assert_allclose(alpha[0] / xi_n, expected, rtol=0, atol=ATOL)


def test_rft3d_worked_alphas_vectorised():
    n = np.array([row[0] for row in RFT3D_WORKED], float)
    v = np.array([row[1] for row in RFT3D_WORKED], float)
    expected = np.array([row[2] for row in RFT3D_WORKED], float)
    np.testing.assert_allclose(ref.rft3d_stress(n, v, 1.0, 0.4), expected, rtol=0, atol=ATOL)


def test_rft3d_coefficient_table_shape():
    assert ref.RFT3D_COEFFS.shape == (3, 20)


def test_rft3d_scale_reference_sand():
    # SPEC 4.4: rho_c = 1650 kg/m^3, mu_int = 0.55 -> xi_n ~ 1.31 MN/m^3.
    assert ref.rft3d_scale(1650.0, 0.55) == pytest.approx(1.31e6, rel=0.01)
