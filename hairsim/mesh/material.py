"""Materials: physical moduli by name (presets) or by value, checked once.

Every builder takes moduli, never spring constants; the builders turn them into spring
constants with the local geometry (``hairsim.mesh.hair``, ``cloth``, ``volume``).

Presets (``material = "NAME"``; explicit keys override them). Sources:

* ``human_hair``: E = 3.9 GPa, G = 1.5 GPa (Robbins, "Chemical and Physical Behavior of
  Human Hair", 5th ed., ch. 9: 3.5-4.5 GPa in tension, wet to dry), radius 40 um (a
  typical 80 um fibre), 1,320 kg/m^3 (keratin). EA = 19.6 N, EI = 7.84e-9 N m^2,
  GJ = 6.03e-9 N m^2, 6.63e-6 kg/m.
* ``cotton``, ``silk``, ``denim``: representative values inside the ranges that the
  Kawabata KES-F instruments report for such fabrics (Kawabata, "The Standardization and
  Analysis of Hand Evaluation", Textile Machinery Society of Japan, 1980; bending
  rigidity B in gf cm^2/cm x 9.81e-5 = N m, shear stiffness G in gf/(cm deg) x 56.2 =
  N/m): tensile stiffness [N/m], shear stiffness [N/m], B [N m], areal density
  [kg/m^2]. Cotton shirting B ~ 0.1 gf cm^2/cm, silk ~ 0.02, denim ~ 0.2.
* ``jelly``: a firm gelatin gum, E = 100 kPa, nu = 0.45, 1,050 kg/m^3 (gelatin gels
  span about 1-100 kPa with concentration; softer ones invert on a 40 cm drop, see
  ``hairsim.mesh.volume``); ``rubber``: natural rubber, E = 2 MPa, nu = 0.49 (Gent, "Engineering with
  Rubber", 3rd ed., ch. 2). The spring network realises nu <= 0.25 (Cauchy's relation);
  see ``hairsim.mesh.volume``.
"""

from __future__ import annotations

import math

PRESETS = {
    "human_hair": dict(kind="hair", youngs_modulus=3.9e9, shear_modulus=1.5e9, radius=40e-6, density=1320.0),
    "cotton": dict(kind="cloth", stretch_stiffness=2000.0, shear_stiffness=50.0, bending_stiffness=1e-5,
                   density=0.15),
    "silk": dict(kind="cloth", stretch_stiffness=500.0, shear_stiffness=10.0, bending_stiffness=2e-6, density=0.06),
    "denim": dict(kind="cloth", stretch_stiffness=5000.0, shear_stiffness=130.0, bending_stiffness=2e-5,
                  density=0.35),
    "jelly": dict(kind="volume", youngs_modulus=1e5, poisson=0.45, density=1050.0),
    "rubber": dict(kind="volume", youngs_modulus=2e6, poisson=0.49, density=1100.0),
}


def preset(name: str, kind: str) -> dict:
    """The moduli of preset ``name`` for an object of ``kind`` (ValueError if it does not fit)."""
    if name not in PRESETS:
        raise ValueError(f"unknown material {name!r}; expected one of {', '.join(PRESETS)}")
    values = dict(PRESETS[name])
    if values.pop("kind") != kind:
        fits = [k for k, v in PRESETS.items() if v["kind"] == kind]
        raise ValueError(f"material {name!r} is not for {kind} objects; {kind} presets: {', '.join(fits) or 'none'}")
    return values


def merge(kind: str, defaults: dict, params: dict) -> dict:
    """``defaults`` updated by ``params``; unknown names and negative or non-finite values
    rejected with one message. A default of None means "not given"."""
    unknown = set(params) - set(defaults)
    if unknown:
        raise ValueError(f"unknown {kind} parameter(s) {', '.join(sorted(unknown))}; expected {', '.join(defaults)}")
    merged = {**defaults, **{k: v for k, v in params.items() if v is not None}}
    for key, value in merged.items():
        if value is None:
            continue
        if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
                and value >= 0):
            raise ValueError(f"{kind} {key} must be a finite number >= 0, got {value!r}")
    return merged


def rod_moduli(p: dict) -> tuple:
    """(EA [N], EI [N m^2], GJ [N m^2], linear density [kg/m] or None) of a hair strand:
    from stretch/bending/twist_stiffness, or from youngs_modulus, shear_modulus and
    radius of a solid circular section (A = pi r^2, I = pi r^4 / 4, J = 2 I; G defaults
    to E / 2.6, nu = 0.3), whose ``density`` is then volumetric [kg/m^3]."""
    if p.get("youngs_modulus") is not None or p.get("radius") is not None:
        if p.get("youngs_modulus") is None or p.get("radius") is None:
            raise ValueError("hair youngs_modulus and radius go together (with shear_modulus optional)")
        e, r = float(p["youngs_modulus"]), float(p["radius"])
        g = float(p["shear_modulus"]) if p.get("shear_modulus") is not None else e / 2.6
        area, inertia = math.pi * r * r, math.pi * r ** 4 / 4
        ea, ei, gj = e * area, e * inertia, g * 2 * inertia
        rho = None if p.get("density") is None else float(p["density"]) * area
        ea = p["stretch_stiffness"] if p.get("stretch_stiffness") is not None else ea
        ei = p["bending_stiffness"] if p.get("bending_stiffness") is not None else ei
        gj = p["twist_stiffness"] if p.get("twist_stiffness") is not None else gj
        return float(ea), float(ei), float(gj), rho
    if p.get("shear_modulus") is not None:
        raise ValueError("hair shear_modulus needs youngs_modulus and radius (or give twist_stiffness)")
    return (float(p["stretch_stiffness"]), float(p["bending_stiffness"]), float(p["twist_stiffness"]),
            None if p.get("density") is None else float(p["density"]))
