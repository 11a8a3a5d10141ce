"""Per-material parameters: scene-file defaults, validation, and the float64 table the compiled loops read.

The table has one row per material and the columns named by the integer constants below (numba treats
these module globals as compile-time constants). EOS kinds: linear elastic p = K0 (rho/rho0 - 1);
Murnaghan p = (K0/n) ((rho/rho0)^n - 1) (seed eq. 14); Sirono (seed eq. 7, docs/PHYSICS.md: the Sirono model).
"""
from __future__ import annotations

import difflib
import math

import numpy as np

from .errors import ConfigError

# ---- column layout of the material table ---------------------------------------------------------------
EOS = 0  # 0 linear elastic, 1 Murnaghan, 2 Sirono
RHO0 = 1  # kg/m^3: reference density (linear, Murnaghan); solid (matrix) density rho_s for Sirono
K0 = 2  # Pa: bulk modulus (linear, Murnaghan); K0 of seed eq. 15 for Sirono
N_MURN = 3  # Murnaghan exponent n (seed eq. 14)
MU = 4  # Pa: fixed shear modulus (dense solids); < 0 means mu = MU_RATIO * K (Sirono)
MU_RATIO = 5  # mu / K for Sirono (docs/PHYSICS.md: mu = K/2)
RHO_I = 6  # kg/m^3: reference density of seed eq. 15
K_FLOOR = 7  # Pa: floor of K(rho) (docs/PHYSICS.md, safeguards: 2 kPa)
K_EXP = 8  # exponent of K(rho) (seed eq. 15: 4)
PHI1 = 9  # compressive strength curve phi1 (seed eq. 10)
PHI2 = 10  # compressive strength curve phi2
PM = 11  # Pa: compressive strength curve pm
DELTA = 12  # dex: compressive strength curve Delta
PHI_CUT = 13  # offset above phi1 below which Sigma is constant (docs/PHYSICS.md: 0.005)
T_A = 14  # tensile strength T = -10^(T_A + T_B phi) Pa (seed eq. 8)
T_B = 15
SHEAR_MODEL = 16  # -1 none (elastic), 0 sqrt(Sigma |T|), 1 Sigma, 2 |T|, 3 C Sigma^beta |T|^(1-beta), 4 constant
SHEAR_C = 17
SHEAR_BETA = 18
YIELD = 19  # Pa: constant shear strength for SHEAR_MODEL 4
LIMITER = 20  # 0 Benz-Asphaug S *= min(Y^2/(3 J2), 1); 1 radial return S *= min(Y/sqrt(3 J2), 1)
ALPHA = 21  # Monaghan-Gingold alpha of this material
BETA = 22  # Monaghan-Gingold beta
RHO_FLOOR = 23  # density floor as a fraction of RHO0 (docs/PHYSICS.md, safeguards: 0.01)
RIGID = 24  # 1: particles of this material move as a rigid body
FRACTURE_ENERGY = 25  # J/m^2: fracture energy G_f of tensile damage (docs/PHYSICS.md: tensile damage); inf = none
WORK_OF_SEPARATION = 26  # J/m^2: work W to open an interface with another body (docs/PHYSICS.md: the interface
# bond); inf = none
N_COLUMNS = 27

EOS_KINDS = {"linear": 0, "murnaghan": 1, "sirono": 2}
SHEAR_MODELS = {"none": -1, "sqrt": 0, "sigma": 1, "tensile": 2, "general": 3, "constant": 4}
LIMITERS = {"benz-asphaug": 0, "radial": 1}
#: compressive strength curves of seed Table 1 and the calibrated dynamic curve: phi1, phi2, pm (Pa), Delta
SIGMA_CURVES = {
    "omnidirectional": (0.12, 0.58, 13.0e3, 0.58),
    "unidirectional": (0.15, 0.33, 5.6e3, 0.33),
    "dynamic_calibrated": (0.12, 0.58, 1.3e3, 0.58),
}

_COMMON = {"eos": None, "rigid": False, "alpha": 0.0, "beta": 0.0, "density_floor": 0.01}
DEFAULTS: dict[str, dict] = {
    # dense elastic solid, linear EOS
    "linear": {**_COMMON, "eos": "linear", "rho0": 1000.0, "K0": 1.0e6, "mu": 5.0e5,
               "shear_model": "none", "yield_strength": math.inf, "limiter": "benz-asphaug"},
    # glass projectile (seed eq. 14)
    "murnaghan": {**_COMMON, "eos": "murnaghan", "rho0": 2540.0, "K0": 5.0e9, "n": 4.0, "mu": 2.5e9,
                  "shear_model": "none", "yield_strength": math.inf, "limiter": "benz-asphaug"},
    # porous RBD dust (seed sections 3-4, docs/PHYSICS.md: materials and scenes)
    "sirono": {**_COMMON, "eos": "sirono", "rho_s": 2000.0, "phi0": 0.15, "K0": 3.0e5, "rho_i": 300.0,
               "K_floor": 2000.0, "K_exponent": 4.0, "mu_ratio": 0.5, "sigma_curve": "dynamic_calibrated",
               "phi1": None, "phi2": None, "pm": None, "Delta": None, "phi_cut_offset": 0.005,
               "T_a": 2.8, "T_b": 1.48, "shear_model": "sqrt", "shear_C": 1.0, "shear_beta": 0.5,
               "yield_strength": math.inf, "limiter": "benz-asphaug", "fracture_energy": None,
               "work_of_separation": None},
}


def _check_keys(where: str, given: dict, allowed: dict) -> None:
    for k in given:
        if k not in allowed:
            close = difflib.get_close_matches(k, list(allowed), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ConfigError(f"{where}: unknown key {k!r}{hint} (allowed: {', '.join(sorted(allowed))})")


def _positive(where: str, d: dict, key: str, allow_zero: bool = False, allow_inf: bool = False) -> None:
    v = d[key]
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and (v >= 0 if allow_zero else v > 0)
    ok = ok and (allow_inf or math.isfinite(v)) and not math.isnan(v)
    if not ok:
        rng = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{where}.{key} = {v!r}: must be a finite number {rng}")


def resolve_material(name: str, spec: dict) -> dict:
    """Fill defaults into the scene's material `spec` and validate it; returns the resolved dict."""
    where = f"materials.{name}"
    eos = spec.get("eos")
    if eos not in DEFAULTS:
        raise ConfigError(f"{where}.eos = {eos!r}: allowed {', '.join(DEFAULTS)}")
    base = DEFAULTS[eos]
    _check_keys(where, spec, base)
    out = {**base, **spec}
    if eos == "sirono":
        curve = out["sigma_curve"]
        if curve not in SIGMA_CURVES:
            raise ConfigError(f"{where}.sigma_curve = {curve!r}: allowed {', '.join(SIGMA_CURVES)}")
        for key, val in zip(("phi1", "phi2", "pm", "Delta"), SIGMA_CURVES[curve]):
            if out[key] is None:
                out[key] = val
        for key in ("rho_s", "K0", "rho_i", "K_floor", "K_exponent", "pm", "Delta", "phi2"):
            _positive(where, out, key)
        _positive(where, out, "mu_ratio", allow_zero=True)
        _positive(where, out, "phi1", allow_zero=True)
        if not out["phi1"] < out["phi2"] < 1.0:
            raise ConfigError(f"{where}: phi1 = {out['phi1']!r}, phi2 = {out['phi2']!r}: need 0 <= phi1 < phi2 < 1")
        # phi0 >= phi2 is allowed: Sigma = +inf there, so the dust cannot compact (elastic in compression, plastic
        # in tension and shear) -- the seed's shifted unidirectional curve (phi2 = 0.33) on phi0 = 0.35 aggregates
        for key in ("fracture_energy", "work_of_separation"):
            if out[key] is not None:
                _positive(where, out, key)
        if not 0.0 < out["phi0"] < 1.0:
            raise ConfigError(f"{where}.phi0 = {out['phi0']!r}: allowed 0 < phi0 < 1 (a filling factor; "
                              f"phi0 >= phi2 = {out['phi2']} means no compaction: Sigma = inf)")
    else:
        for key in ("rho0", "K0"):
            _positive(where, out, key)
        _positive(where, out, "mu", allow_zero=True)
        if eos == "murnaghan":
            _positive(where, out, "n")
    if out["shear_model"] not in SHEAR_MODELS:
        raise ConfigError(f"{where}.shear_model = {out['shear_model']!r}: allowed {', '.join(SHEAR_MODELS)}")
    if out["limiter"] not in LIMITERS:
        raise ConfigError(f"{where}.limiter = {out['limiter']!r}: allowed {', '.join(LIMITERS)}")
    if out["shear_model"] == "constant":
        _positive(where, out, "yield_strength", allow_inf=True)
    if eos != "sirono" and out["shear_model"] not in ("none", "constant"):
        raise ConfigError(f"{where}.shear_model = {out['shear_model']!r}: a {eos} material allows none or constant "
                          "(the Sirono strength relations need eos = 'sirono')")
    for key in ("alpha", "beta"):
        _positive(where, out, key, allow_zero=True)
    if not isinstance(out["rigid"], bool):
        raise ConfigError(f"{where}.rigid = {out['rigid']!r}: allowed true or false")
    return out


def reference_density(mat: dict) -> float:
    """Initial density of a resolved material (kg/m^3): phi0 rho_s for Sirono, rho0 otherwise."""
    return mat["phi0"] * mat["rho_s"] if mat["eos"] == "sirono" else mat["rho0"]


def material_table(materials: list[dict]) -> np.ndarray:
    """Pack resolved materials into the (n_materials, N_COLUMNS) float64 table."""
    t = np.zeros((len(materials), N_COLUMNS))
    for i, m in enumerate(materials):
        r = t[i]
        r[EOS] = EOS_KINDS[m["eos"]]
        r[SHEAR_MODEL] = SHEAR_MODELS[m["shear_model"]]
        r[LIMITER] = LIMITERS[m["limiter"]]
        r[YIELD] = m["yield_strength"]
        r[ALPHA], r[BETA] = m["alpha"], m["beta"]
        r[RHO_FLOOR] = m["density_floor"]
        r[RIGID] = 1.0 if m["rigid"] else 0.0
        r[FRACTURE_ENERGY] = math.inf if m.get("fracture_energy") is None else m["fracture_energy"]
        r[WORK_OF_SEPARATION] = math.inf if m.get("work_of_separation") is None else m["work_of_separation"]
        r[K0] = m["K0"]
        if m["eos"] == "sirono":
            r[RHO0] = m["rho_s"]
            r[MU] = -1.0
            r[MU_RATIO] = m["mu_ratio"]
            r[RHO_I], r[K_FLOOR], r[K_EXP] = m["rho_i"], m["K_floor"], m["K_exponent"]
            r[PHI1], r[PHI2], r[PM], r[DELTA] = m["phi1"], m["phi2"], m["pm"], m["Delta"]
            r[PHI_CUT] = m["phi_cut_offset"]
            r[T_A], r[T_B] = m["T_a"], m["T_b"]
            r[SHEAR_C], r[SHEAR_BETA] = m["shear_C"], m["shear_beta"]
        else:
            r[RHO0] = m["rho0"]
            r[MU] = m["mu"]
            r[N_MURN] = m.get("n", 1.0)
    return t
