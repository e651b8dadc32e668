"""Granular media: named, cited parameter records for the two force models (SPEC §4.4).

A :class:`Medium` holds everything the per-element stress needs: Li's Fourier coefficients and
the DRFM scale zeta, the 3D-RFT friction coefficients, the bulk density and the dynamic
coefficient lambda. Every field can be overridden (``dataclasses.replace`` or
:meth:`Medium.with_overrides`), and a medium can be written and read as TOML with the same
field names (units in the key names).
"""

import json
import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np

from ..config import read_toml
from ..errors import InputError
from ..kernels import stress
from ..kernels.constants import GRAVITY_M_S2
from ..limits import MAX_SCALE_N_PER_M3
from ..validate import check_number, check_range, is_finite_number

#: Order of Li's coefficients everywhere in sandsteer (SPEC §4.1).
LI_NAMES = ("A00", "A10", "B11", "B01", "B-11", "C11", "C01", "C-11", "D10")

#: Li, Zhang & Goldman (Science 2013): the "generic" set (dimensionless, scaled by zeta,
#: normalised so that alpha_z(0, pi/2) = 1) and the two poppy-seed sets [N/cm^3].
LI_GENERIC = (0.206, 0.169, 0.212, 0.358, 0.055, -0.124, 0.253, 0.007, 0.088)
LI_POPPY_LOOSE = (0.051, 0.047, 0.053, 0.083, 0.020, -0.026, 0.057, 0.000, 0.025)
LI_POPPY_CLOSE = (0.094, 0.092, 0.092, 0.151, 0.035, -0.039, 0.086, 0.018, 0.046)

#: Agarwal, Goldman & Kamrin (PNAS 2023) 3D-RFT fit, SPEC §4.2b: row i is f_(i+1), column
#: k-1 the basis term T_k. (SPEC notes public copies disagree on c2,17 and c3,16; these are
#: the values two independent copies agree on.)
RFT3D_COEFFICIENTS = np.array(
    [
        [0.00212, -0.02320, -0.20890, -0.43083, -0.00259, 0.48872, -0.00415, 0.07204, -0.02750, -0.08772,
         0.01992, -0.45961, 0.40799, -0.10107, -0.06576, 0.05664, -0.09269, 0.01892, 0.01033, 0.15120],
        [-0.06796, -0.10941, 0.04725, -0.06914, -0.05835, -0.65880, -0.11985, -0.25739, -0.26834, 0.02692,
         -0.00736, 0.63758, 0.08997, 0.21069, 0.04748, 0.20406, 0.18519, 0.04934, 0.13527, -0.33207],
        [-0.02634, -0.03436, 0.45256, 0.00835, 0.02553, -1.31290, -0.05532, 0.06790, -0.16404, 0.02287,
         0.02927, 0.95406, -0.00131, -0.11028, 0.01487, -0.02730, 0.10911, -0.04097, 0.07881, -0.27519],
    ]
)
RFT3D_COEFFICIENTS.setflags(write=False)

N_PER_CM3 = 1e6  # 1 N/cm^3 in N/m^3

#: theta_0 of the leading ramp (SPEC §4 step 3) of every preset [deg], chosen by measurement
#: (benchmarks/force_continuity.py, benchmarks/ramp_rover.py; issue 12): the smallest whole degree
#: at which the jump of the wrench between slip angle 0 and +-0.01 deg (its even part, what a
#: switching face makes) stays within 0.1 % of |F| and of |M| for the default smooth and spiral
#: wheels, locked and rolling, at 8, 14 and 20 mm and spin 0. Worst case, the smooth wheel's M:
#: 45 % at 0 deg (the sharp rule), 0.16 % at 3, 0.10 % at 5, 0.086 % at 6. The odd part, the
#: wheel's smooth lateral response, is linear in the slip angle whatever theta_0 (up to 0.14 % of
#: |M| for the rolling spiral wheel at 0.01 deg). Larger theta_0 buys little more: the rolling
#: spiral wheel's jump over all lug phases is 0.21 % at 6 deg and 0.15 % at 8 (at phases where
#: only lug tips touch, |F| < 0.2 N), while G6 moves away from the published sharp rule (eps_RMS
#: +5 % at 6 deg, +10 % at 10) and its mesh sensitivity stays (eps_RMS on a 4x finer wheel +2.4 %
#: at 0 deg, +1.9 % at 6, +1.5 % at 10: the centroid quadrature's, not the leading switch's; with
#: --quadrature clipped it is +0.05 % at 0 deg and -0.74 % at 6, E_dist within 0.3 % at both).
DEFAULT_LEADING_RAMP_DEG = 6.0

#: Force models by name: the kernel's model id.
MODELS = {"drfm": stress.MODEL_DRFM, "rft3d": stress.MODEL_RFT3D}


def model_id(model):
    """The kernels' id of the force model named ``model`` (:data:`MODELS`), or InputError for
    any other name: the one check of a model name, which the records (SimulationSettings, and
    through it SweepConfig) and the force functions call."""
    try:
        return MODELS[model]
    except (KeyError, TypeError):
        raise InputError(f"unknown force model {model!r} (choose from {', '.join(MODELS)})") from None


def li_drag_of_horizontal_plate(coefficients):
    """alpha_x(beta = 0, gamma = 0) of Li's fit: the drag of a horizontal plate moved
    horizontally, used as DRFM's lateral coefficient (0.136 for the generic set, SPEC §4.2a.4)."""
    a00, a10, b11, b01, bm11, c11, c01, cm11, d10 = coefficients
    return c11 + c01 + cm11


@dataclass(frozen=True)
class Medium:
    """One granular medium, SI units (SPEC §4.4).

    zeta_N_per_m3 multiplies Li's coefficients (DRFM scale); li_coefficients are in the order
    of :data:`LI_NAMES`; li_lateral is DRFM's lateral coefficient alpha_y / zeta (None: the
    drag of a horizontal plate, :func:`li_drag_of_horizontal_plate`); mu_internal sets the
    3D-RFT scale xi_n = rho g (894 mu^3 - 386 mu^2 + 89 mu) unless xi_n_N_per_m3 is given;
    mu_surface caps 3D-RFT's tangential stress; density_kg_per_m3 is the bulk density and
    lambda_dynamic the coefficient of the dynamic term (SPEC §4.3); leading_ramp_deg is theta_0
    of the leading ramp, SPEC §4 step 3, in both models: an element's stress is weighted by
    clamp(n.v_hat / sin theta_0, 0, 1), and 0 is the sharp rule n.v_hat > 1e-9 of the published
    models (see :data:`DEFAULT_LEADING_RAMP_DEG` for the default and why). A scale given
    (zeta_N_per_m3, xi_n_N_per_m3) lies in (0, MAX_SCALE_N_PER_M3] (:mod:`sandsteer.limits`).
    """

    name: str
    source: str
    zeta_N_per_m3: float
    li_coefficients: tuple = LI_GENERIC
    li_lateral: float | None = None
    mu_internal: float = 0.55
    mu_surface: float = 0.4
    density_kg_per_m3: float = 1650.0
    lambda_dynamic: float = 1.0
    xi_n_N_per_m3: float | None = None
    leading_ramp_deg: float = DEFAULT_LEADING_RAMP_DEG

    def __post_init__(self):
        try:
            coefficients = tuple(self.li_coefficients)
        except TypeError:
            coefficients = ()
        # numbers only: float() would also take the string "0.2" and raise ValueError on "x"
        if len(coefficients) != len(LI_NAMES) or not all(map(is_finite_number, coefficients)):
            raise InputError(f"medium {self.name}: li_coefficients needs {len(LI_NAMES)} finite numbers")
        coefficients = tuple(float(c) for c in coefficients)
        object.__setattr__(self, "li_coefficients", coefficients)
        for name in ("zeta_N_per_m3", "mu_internal", "density_kg_per_m3"):
            check_number(f"medium {self.name}: {name}", getattr(self, name), "positive")
        for name in ("mu_surface", "lambda_dynamic"):
            check_number(f"medium {self.name}: {name}", getattr(self, name), "non-negative")
        if self.xi_n_N_per_m3 is not None:
            check_number(f"medium {self.name}: xi_n_N_per_m3", self.xi_n_N_per_m3, "positive")
        for name in ("zeta_N_per_m3", "xi_n_N_per_m3"):  # a scale up to MAX_SCALE_N_PER_M3 (a typo's guard)
            if getattr(self, name) is not None:
                check_range(f"medium {self.name}", name, getattr(self, name), 0.0, MAX_SCALE_N_PER_M3, "N/m^3",
                            open_ends=(True, False))
        if self.li_lateral is not None:
            check_number(f"medium {self.name}: li_lateral", self.li_lateral, "non-negative")
        check_number(f"medium {self.name}: leading_ramp_deg", self.leading_ramp_deg, "non-negative")
        if not self.leading_ramp_deg < 90.0:
            raise InputError(f"medium {self.name}: leading_ramp_deg must lie in [0, 90) deg, "
                             f"got {self.leading_ramp_deg!r}")
        # -0.0 passes as 0 but would be written "-0.0": stored as +0.0, the sharp rule's TOML
        object.__setattr__(self, "leading_ramp_deg", float(self.leading_ramp_deg) + 0.0)

    @property
    def leading_ramp_inverse(self):
        """1/sin(theta_0) [-] of the leading ramp as the kernels take it; 0 for the sharp rule."""
        if self.leading_ramp_deg == 0.0:
            return 0.0
        return 1.0 / math.sin(math.radians(self.leading_ramp_deg))

    @property
    def lateral(self):
        """DRFM lateral coefficient alpha_y / zeta [-]."""
        if self.li_lateral is not None:
            return float(self.li_lateral)
        return li_drag_of_horizontal_plate(self.li_coefficients)

    @property
    def xi_n(self):
        """3D-RFT media scale xi_n [N/m^3] (SPEC §4.2b step 7)."""
        if self.xi_n_N_per_m3 is not None:
            return float(self.xi_n_N_per_m3)
        mu = self.mu_internal
        return self.density_kg_per_m3 * GRAVITY_M_S2 * (894.0 * mu**3 - 386.0 * mu**2 + 89.0 * mu)

    def scale(self, model):
        """The model's media scale [N/m^3]: zeta for drfm, xi_n for rft3d."""
        return self.zeta_N_per_m3 if model == "drfm" else self.xi_n

    def with_scale(self, model, scale_N_per_m3):
        """The same medium with the chosen model's scale replaced."""
        check_number(f"medium {self.name}: scale", scale_N_per_m3, "positive")
        if model == "drfm":
            return replace(self, zeta_N_per_m3=float(scale_N_per_m3))
        return replace(self, xi_n_N_per_m3=float(scale_N_per_m3))

    def with_overrides(self, **values):
        """A copy with the given fields replaced (validated)."""
        unknown = set(values) - {f.name for f in fields(self)}
        if unknown:
            raise InputError(f"medium {self.name}: unknown field(s) {', '.join(sorted(unknown))}")
        return replace(self, **values)

    def dynamic_coefficient(self):
        """lambda rho_c [kg/m^3], the factor of the dynamic term F_v = -lambda rho |v|^2 (n.v) A v."""
        return self.lambda_dynamic * self.density_kg_per_m3

    def model_params(self, model):
        """The float64 parameter array the stress kernel expects for ``model``."""
        model_id(model)  # refuses any name but drfm and rft3d
        if model == "drfm":
            params = np.empty(stress.DRFM_PARAM_SIZE)
            params[stress.DRFM_PARAM_ZETA] = self.zeta_N_per_m3
            params[stress.DRFM_PARAM_LATERAL] = self.lateral
            params[stress.DRFM_PARAM_LI : stress.DRFM_PARAM_RAMP] = self.li_coefficients
            params[stress.DRFM_PARAM_RAMP] = self.leading_ramp_inverse
            params[stress.DRFM_PARAM_WEIGHTS:] = stress.DRFM_WEIGHT_CONSTANTS
            return params
        params = np.empty(stress.RFT3D_PARAM_SIZE)
        params[stress.RFT3D_PARAM_XI] = self.xi_n
        params[stress.RFT3D_PARAM_MU_SURF] = self.mu_surface
        params[stress.RFT3D_PARAM_C : stress.RFT3D_PARAM_RAMP] = RFT3D_COEFFICIENTS.ravel()
        params[stress.RFT3D_PARAM_RAMP] = self.leading_ramp_inverse
        return params

    def to_toml(self):
        """TOML text that :func:`load_medium` reads back to an equal medium."""
        data = asdict(self)
        lines = ["# sandsteer medium", f"name = {_toml_str(self.name)}", f"source = {_toml_str(self.source)}"]
        for key, value in data.items():
            if key in ("name", "source", "li_coefficients") or value is None:
                continue
            lines.append(f"{key} = {float(value)!r}")
        lines.append("")
        lines.append("[li_coefficients]")
        lines += [f'"{n}" = {c!r}' for n, c in zip(LI_NAMES, self.li_coefficients)]
        return "\n".join(lines) + "\n"


def _toml_str(text):
    # a JSON string is a TOML basic string, control characters (newline, tab) escaped; TOML
    # also wants DEL escaped, which JSON leaves alone
    return json.dumps(str(text), ensure_ascii=False).replace("\x7f", "\\u007f")


_QUARTZ = (
    "Reference dry quartz sand of the study (grain 0.5-0.8 mm, bulk density 1650 kg/m^3), SPEC §4.4. "
    "zeta = 1.0 N/cm^3 is an estimate (published sands span 0.5-3 N/cm^3): calibrate it from a "
    "measured static sinkage or drive. mu_internal 0.55 gives xi_n = 1.31 MN/m^3 (Agarwal et al. PNAS 2023 "
    "scaling); mu_surface 0.4, lambda 1."
)

#: Named presets (SPEC §4.4). Numbers not given by the cited source are marked as estimates.
PRESETS = {
    "quartz_sand": Medium("quartz_sand", _QUARTZ, 1.0 * N_PER_CM3),
    "poppy_seeds_loose": Medium(
        "poppy_seeds_loose",
        "Li, Zhang & Goldman, Science 339 (2013): loosely packed poppy seeds, coefficients in N/cm^3 "
        "(zeta = 1 N/cm^3). Bulk density 640 kg/m^3 (estimate: grain ~1.1 g/cm^3 at packing 0.58); "
        "mu_internal 0.44 is an estimate chosen so that the 3D-RFT scale matches the DRFM plate stress.",
        1.0 * N_PER_CM3,
        LI_POPPY_LOOSE,
        mu_internal=0.44,
        density_kg_per_m3=640.0,
    ),
    "poppy_seeds_close": Medium(
        "poppy_seeds_close",
        "Li, Zhang & Goldman, Science 339 (2013): closely packed poppy seeds, coefficients in N/cm^3 "
        "(zeta = 1 N/cm^3). Bulk density 680 kg/m^3 (estimate: packing 0.62); mu_internal 0.53 is an "
        "estimate chosen so that the 3D-RFT scale matches the DRFM plate stress.",
        1.0 * N_PER_CM3,
        LI_POPPY_CLOSE,
        mu_internal=0.53,
        density_kg_per_m3=680.0,
    ),
    "glass_beads": Medium(
        "glass_beads",
        "Glass beads, generic Li set with zeta = 0.33 N/cm^3 (SPEC §4.4, after Li et al. 2013). Bulk density "
        "1500 kg/m^3 and mu_internal 0.351 (friction angle ~19 deg) are estimates; the latter makes the 3D-RFT "
        "scale match zeta.",
        0.33 * N_PER_CM3,
        mu_internal=0.351,
        density_kg_per_m3=1500.0,
    ),
    "mojave_mars_simulant": Medium(
        "mojave_mars_simulant",
        "Mojave Mars simulant, generic Li set with zeta = 3.05 N/cm^3 (SPEC §4.4). Bulk density 1650 kg/m^3 "
        "and mu_internal 0.71 (friction angle ~35 deg) are estimates; the latter makes the 3D-RFT scale match zeta.",
        3.05 * N_PER_CM3,
        mu_internal=0.71,
        density_kg_per_m3=1650.0,
    ),
}

DEFAULT_MEDIUM = "quartz_sand"


def load_medium(spec):
    """A medium from a preset name or a TOML file path (``--medium NAME|FILE.toml``).

    A TOML file gives any fields of :class:`Medium`; fields it leaves out come from the preset
    named by its ``base`` key (default quartz_sand). Li's coefficients are a table keyed by
    the names in :data:`LI_NAMES`.
    """
    spec = str(spec)
    if spec in PRESETS:
        return PRESETS[spec]
    path = Path(spec)
    if path.suffix.lower() != ".toml" and not path.exists():
        raise InputError(f"unknown medium {spec!r}: give a preset ({', '.join(PRESETS)}) or a .toml file")
    data = read_toml(path, "medium file")
    return medium_from_dict(data, where=f"medium file {spec}")


def medium_from_dict(data, where="medium"):
    """Build a medium from a mapping of field names (as in a TOML file)."""
    data = dict(data)
    base_name = data.pop("base", DEFAULT_MEDIUM)
    if not isinstance(base_name, str) or base_name not in PRESETS:
        raise InputError(f"{where}: unknown base medium {base_name!r}")
    base = PRESETS[base_name]
    names = {f.name for f in fields(Medium)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise InputError(f"{where}: unknown key(s) {', '.join(unknown)}")
    if "li_coefficients" in data:
        table = data["li_coefficients"]
        if not isinstance(table, dict) or set(table) != set(LI_NAMES):
            raise InputError(f"{where}: [li_coefficients] must give exactly {', '.join(LI_NAMES)}")
        data["li_coefficients"] = tuple(table[n] for n in LI_NAMES)
    data.setdefault("name", base.name if base_name != DEFAULT_MEDIUM or "name" not in data else data["name"])
    data.setdefault("source", f"{where} (based on {base.name})")
    try:
        return replace(base, **data)
    except TypeError as exc:
        raise InputError(f"{where}: {exc}") from None
