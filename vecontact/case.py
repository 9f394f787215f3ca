"""The case: one validated problem statement that every solver takes.

All fields are SI. The modulus convention is written once, here:

    E is defined by ``2/E = (1-nu_1^2)/E_1 + (1-nu_2^2)/E_2`` (docs/model.md
    section 3), i.e. E = 2 E* with E* the usual contact modulus. Every
    modulus in :class:`Material` is such an E.

The viscoelastic material is given by its creep compliance (docs/model.md
section 4) as a generalized Kelvin-Voigt series::

    C(t) = 1/E(t) = 1/E_0 + sum_k (1/E_k) (1 - exp(-t/tau_k)),
    1/E_inf = 1/E_0 + sum_k 1/E_k

The standard linear solid (``E_inf, E_0, tau``) is the one-term case with
``1/E_1 = 1/E_inf - 1/E_0``.

A case is read from TOML (see docs/interface.md); unknown sections or keys are
errors with the closest valid name suggested.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from forces import VanDerWaals
from vecontact.cantilever import Cantilever
from vecontact.drive import Drive
from vecontact.errors import CaseError
from vecontact.powerlaw import TARGET_ERROR, PowerLawFit, fit_power_law, power_law_compliance

__all__ = [
    "Cantilever",
    "Case",
    "CreepTerm",
    "DEFAULT_CASE_TOML",
    "FemSettings",
    "Geometry",
    "Material",
    "Numerics",
    "default_case",
    "load_case",
]

DEFAULT_CASE_TOML = """\
# docs/model.md §8, case 3: a loading-unloading loop at 1 um/s
[geometry]
radius = 10e-6

[forces]
hamaker = 1e-19
z0 = 0.5e-9

[material]
E_inf = 1e9
E_0 = 1e10
tau = 1e-3

[drive]
kind = "triangle"
start = 10e-9
turn = -10e-9
speed = 1e-6
"""


# -- field checks -------------------------------------------------------------
def _number(name: str, value: Any, expected: str = "a number") -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise CaseError(name, f"must be {expected}, got {value!r}")
    value = float(value)
    if math.isnan(value):
        raise CaseError(name, f"must be {expected}, got NaN")
    return value


def _positive(name: str, value: Any, *, allow_inf: bool = False) -> float:
    value = _number(name, value, "a number > 0" + (" (inf allowed)" if allow_inf else ""))
    if math.isinf(value) and not allow_inf:
        raise CaseError(name, f"must be finite and > 0, got {value}")
    if not value > 0:
        raise CaseError(name, f"must be > 0, got {value:g}")
    return value


def _interval(name: str, value: Any, lo: float, hi: float, *, open_lo: bool = False) -> float:
    """A number in [lo, hi] (or (lo, hi] with ``open_lo``)."""
    text = f"{'(' if open_lo else '['}{lo:g}, {hi:g}]"
    v = _number(name, value, f"a number in {text}")
    if not ((lo < v) if open_lo else (lo <= v)) or not v <= hi:
        raise CaseError(name, f"must be in {text}; got {v:g}")
    return v


def _integer(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """An integer >= lo (and <= hi when given); booleans are not integers."""
    ok = isinstance(value, int) and not isinstance(value, bool) and value >= lo
    if hi is None:
        if not ok:
            raise CaseError(name, f"must be an integer >= {lo}; got {value!r}")
    elif not (ok and value <= hi):
        raise CaseError(name, f"must be an integer in [{lo}, {hi}]; got {value!r}")
    return value


def _optional_positive(name: str, value: Any) -> float | None:
    return None if value is None else _positive(name, value)


def _choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    if value not in choices:
        hint = difflib.get_close_matches(str(value), choices, n=1)
        extra = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise CaseError(name, f"must be one of {', '.join(map(repr, choices))}; got {value!r}{extra}")
    return value


# -- sections -----------------------------------------------------------------
@dataclass(frozen=True)
class Geometry:
    """Effective radius ``R = (1/R1 + 1/R2)^-1`` of the two bodies.

    Parameters
    ----------
    radius
        Effective radius R, m (> 0).
    radius_1, radius_2
        The two radii, m, when given that way (``inf`` = flat); kept so
        that the FEM can build the body.
    """

    radius: float  #: m
    radius_1: float | None = None  #: m
    radius_2: float | None = None  #: m

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive("geometry.radius", self.radius))
        for key in ("radius_1", "radius_2"):
            v = getattr(self, key)
            if v is not None:
                object.__setattr__(self, key, _positive(f"geometry.{key}", v, allow_inf=True))

    @classmethod
    def from_dict(cls, d: dict) -> Geometry:
        _check_keys("geometry", d, ("radius", "radius_1", "radius_2"))
        if "radius" in d:
            if "radius_1" in d or "radius_2" in d:
                raise CaseError("geometry", "give either radius or radius_1 and radius_2, not both")
            return cls(radius=d["radius"])
        if "radius_1" not in d or "radius_2" not in d:
            raise CaseError("geometry.radius", "is required (or both radius_1 and radius_2)")
        # "inf" (a string) is accepted because JSON has no infinity
        r1, r2 = (
            _positive(f"geometry.{k}", math.inf if d[k] == "inf" else d[k], allow_inf=True)
            for k in ("radius_1", "radius_2")
        )
        if math.isinf(r1) and math.isinf(r2):
            raise CaseError("geometry", "radius_1 and radius_2 cannot both be inf (two flats)")
        return cls(radius=1.0 / (1.0 / r1 + 1.0 / r2), radius_1=r1, radius_2=r2)

    def to_dict(self) -> dict:
        if self.radius_1 is not None:
            return {"radius_1": self.radius_1, "radius_2": self.radius_2}
        return {"radius": self.radius}


@dataclass(frozen=True)
class CreepTerm:
    """One Kelvin-Voigt term ``(1/modulus) (1 - exp(-t/tau))`` of C(t)."""

    modulus: float  #: Pa
    tau: float  #: s, retardation (creep) time


@dataclass(frozen=True)
class Material:
    """Creep compliance ``1/E(t)`` (module docstring), moduli in Pa.

    Parameters
    ----------
    E_0
        Instantaneous modulus, Pa (> 0).
    terms
        Kelvin-Voigt terms; empty for an elastic body.
    sls_E_inf
        Set by :meth:`standard_linear_solid` only: E_inf exactly as
        given, so that :meth:`to_dict` writes back the user's value
        (``1/(1/E_0 + 1/E_1)`` differs from it in the last digit).
        Not part of equality.
    """

    E_0: float  #: Pa
    terms: tuple[CreepTerm, ...] = ()
    sls_E_inf: float | None = field(default=None, repr=False, compare=False)  #: Pa
    #: power-law creep ``C = 1/E_0 + C_1 t^m`` (vecontact.powerlaw): C_1, Pa^-1 s^-m
    power_coefficient: float | None = None
    #: m, in (0, 1)
    power_exponent: float | None = None
    #: the Kelvin-Voigt fit behind ``terms`` (set by :meth:`fitted`)
    power_fit: PowerLawFit | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "E_0", _positive("material.E_0", self.E_0))
        if (self.power_coefficient is None) != (self.power_exponent is None):
            raise CaseError("material.power_exponent" if self.power_exponent is None
                            else "material.power_coefficient",
                            "is required: power-law creep needs both power_coefficient and "
                            "power_exponent")
        if self.power_coefficient is not None:
            object.__setattr__(self, "power_coefficient",
                               _positive("material.power_coefficient", self.power_coefficient))
            m = _number("material.power_exponent", self.power_exponent, "a number in (0, 1)")
            if not 0.0 < m < 1.0:
                raise CaseError("material.power_exponent", f"must be in (0, 1); got {m:g}")
            object.__setattr__(self, "power_exponent", m)
        object.__setattr__(self, "terms", tuple(self.terms))
        for i, term in enumerate(self.terms):
            _positive(f"material.terms[{i}].E", term.modulus)
            _positive(f"material.terms[{i}].tau", term.tau)
        if self.sls_E_inf is not None:
            derived = 1.0 / (1.0 / self.E_0 + sum(1.0 / t.modulus for t in self.terms))
            if len(self.terms) != 1 or not math.isclose(self.sls_E_inf, derived, rel_tol=1e-9):
                raise CaseError(
                    "material.E_inf",
                    f"{self.sls_E_inf:g} Pa is inconsistent with E_0 and the creep term "
                    f"(which give {derived:g} Pa); build the material with standard_linear_solid",
                )

    @classmethod
    def elastic(cls, modulus: float) -> Material:
        return cls(E_0=_positive("material.E", modulus))

    @classmethod
    def standard_linear_solid(cls, E_inf: float, E_0: float, tau: float) -> Material:
        E_inf = _positive("material.E_inf", E_inf)
        E_0 = _positive("material.E_0", E_0)
        tau = _positive("material.tau", tau)
        if not E_0 > E_inf:
            raise CaseError(
                "material.E_0",
                f"must be > material.E_inf ({E_inf:g} Pa) for a viscoelastic solid; got "
                f"{E_0:g} Pa (use a single key E = ... for an elastic body)",
            )
        return cls(E_0=E_0, terms=(CreepTerm(1.0 / (1.0 / E_inf - 1.0 / E_0), tau),), sls_E_inf=E_inf)

    @property
    def is_elastic(self) -> bool:
        return not self.terms and not self.is_power_law

    @property
    def is_power_law(self) -> bool:
        return self.power_coefficient is not None

    def fitted(self, t_end: float) -> Material:
        """A power law with its Kelvin-Voigt series for ``[0, t_end]`` (s).

        The solvers see only ``terms``; :meth:`compliance` stays the
        exact law and :meth:`series_compliance` is what they integrate.
        """
        try:
            fit = fit_power_law(self.E_0, self.power_coefficient, self.power_exponent, t_end)
        except ValueError as exc:
            raise CaseError("material.power_exponent",
                            f"{exc} over the drive's {t_end:g} s (needs < "
                            f"{TARGET_ERROR:.2%}); an exponent this close to 0 or 1 is "
                            "not representable") from None
        terms = tuple(CreepTerm(1.0 / a, tau) for a, tau in zip(fit.amplitudes, fit.taus,
                                                                 strict=True))
        return dataclasses.replace(self, terms=terms, power_fit=fit)

    @property
    def E_inf(self) -> float:
        """Long-time (relaxed) modulus, Pa."""
        if self.sls_E_inf is not None:
            return self.sls_E_inf
        if not self.terms:
            return self.E_0
        return 1.0 / (1.0 / self.E_0 + sum(1.0 / t.modulus for t in self.terms))

    @property
    def taus(self) -> np.ndarray:
        return np.array([t.tau for t in self.terms])

    @property
    def creep_amplitudes(self) -> np.ndarray:
        """Compliance amplitudes ``1/E_k``, 1/Pa."""
        return np.array([1.0 / t.modulus for t in self.terms])

    def compliance(self, t: float | np.ndarray) -> np.ndarray:
        """Creep compliance ``C(t) = 1/E(t)``, 1/Pa, for t >= 0 (s).

        The exact law: for power-law creep ``1/E_0 + C_1 t^m``, not the
        series the solvers integrate (:meth:`series_compliance`).
        """
        if self.is_power_law:
            return power_law_compliance(t, self.E_0, self.power_coefficient, self.power_exponent)
        return self.series_compliance(t)

    def series_compliance(self, t: float | np.ndarray) -> np.ndarray:
        """The Kelvin-Voigt series ``1/E_0 + sum_k (1 - exp(-t/tau_k))/E_k``, 1/Pa."""
        t = np.asarray(t, dtype=float)
        c = np.full_like(t, 1.0 / self.E_0)
        for term in self.terms:
            c = c + (1.0 - np.exp(-t / term.tau)) / term.modulus
        return c

    @classmethod
    def from_dict(cls, d: dict) -> Material:
        _check_keys("material", d, MATERIAL_KEYS)
        power = [k for k in ("power_coefficient", "power_exponent") if k in d]
        if power:
            extra = sorted(set(d) - {"E_0", "power_coefficient", "power_exponent"})
            if extra:
                raise CaseError(
                    f"material.{extra[0]}",
                    "power-law creep takes only E_0, power_coefficient and power_exponent "
                    "(E_inf = 0; no tau, terms or E)")
            for key in ("E_0", "power_coefficient", "power_exponent"):
                if key not in d:
                    raise CaseError(f"material.{key}", "is required for power-law creep")
            return cls(E_0=d["E_0"], power_coefficient=d["power_coefficient"],
                       power_exponent=d["power_exponent"])
        if "E" in d:
            extra = sorted(set(d) - {"E"})
            if extra:
                raise CaseError("material", f"an elastic body takes only E; remove {extra}")
            return cls.elastic(d["E"])
        if "terms" in d:
            if "E_inf" in d or "tau" in d:
                raise CaseError(
                    "material.terms",
                    "with terms give E_0 and the terms only; E_inf follows from "
                    "1/E_inf = 1/E_0 + sum 1/E_k",
                )
            if "E_0" not in d:
                raise CaseError("material.E_0", "is required with terms")
            raw = d["terms"]
            if not isinstance(raw, list) or not raw:
                raise CaseError("material.terms", "must be a non-empty list of {E = ..., tau = ...}")
            terms = []
            for i, t in enumerate(raw):
                if not isinstance(t, dict):
                    raise CaseError(f"material.terms[{i}]", "must be a table {E = ..., tau = ...}")
                _check_keys(f"material.terms[{i}]", t, ("E", "tau"))
                for key in ("E", "tau"):
                    if key not in t:
                        raise CaseError(f"material.terms[{i}].{key}", "is required")
                terms.append(
                    CreepTerm(
                        _positive(f"material.terms[{i}].E", t["E"]),
                        _positive(f"material.terms[{i}].tau", t["tau"]),
                    )
                )
            return cls(E_0=d["E_0"], terms=tuple(terms))
        for key in ("E_inf", "E_0", "tau"):
            if key not in d:
                raise CaseError(
                    f"material.{key}",
                    "is required (give E_inf, E_0, tau; or E for an elastic body; or E_0 "
                    "and terms)",
                )
        return cls.standard_linear_solid(d["E_inf"], d["E_0"], d["tau"])

    def to_dict(self) -> dict:
        """The case-file form; ``from_dict(to_dict())`` gives an equal material.

        An SLS built from ``E_inf, E_0, tau`` is written in that form; a
        material built from terms keeps the terms form (exact moduli).
        """
        if self.is_power_law:
            return {"E_0": self.E_0, "power_coefficient": self.power_coefficient,
                    "power_exponent": self.power_exponent}
        if self.is_elastic:
            return {"E": self.E_0}
        if self.sls_E_inf is not None:
            return {"E_inf": self.sls_E_inf, "E_0": self.E_0, "tau": self.terms[0].tau}
        return {"E_0": self.E_0, "terms": [{"E": t.modulus, "tau": t.tau} for t in self.terms]}


@dataclass(frozen=True)
class Numerics:
    """Numerical settings of the half-space solver (SI). See README.

    ``None`` means "chosen automatically from the case".
    """

    method: str = "newton"  # newton (default) | picard | cda
    grid: str = "graded"  # graded | uniform | edge (follows the contact edge)
    dr: float | None = None  #: m, finest radial spacing
    n_points: int | None = None  # uniform grid: number of nodes
    r_fine: float | None = None  #: m, extent of the fine zone (graded)
    r_max: float | None = None  #: m, grid extent
    growth: float = 1.1  # graded grid: spacing ratio beyond r_fine
    pressure_order: int | None = None  # pressure interpolation: 1 linear, 2 quadratic (auto)
    step_tol: float = 4e-12  #: m, local error tolerance of adaptive steps
    max_drive_step: float = 0.5e-9  #: m
    drive_step: float | None = None  #: m, fixed drive step (picard: 0.01 nm)
    newton_tol: float = 1e-5  # relative to z0 (5 fm for z0 = 0.5 nm)
    max_iterations: int = 60
    picard_mixing: float = 0.1  # largest Picard mixing parameter
    picard_min_iterations: int = 20
    picard_max_iterations: int = 3000
    profile_spacing: float = 2e-9  #: m of h0 between saved profiles
    trace_unstable: bool = False  # static drive: also report unstable branch

    METHODS = ("newton", "picard", "cda")

    def _check_edge_grid(self) -> None:
        """Keys that a grid following the contact edge makes meaningless."""
        if self.method != "newton":
            raise CaseError("numerics.grid", f"'edge' is for method = 'newton' (the {self.method} "
                            "method runs on a fixed grid)")
        meaningless = {
            "n_points": "the node count follows from the edge band and its grading",
            "r_fine": "there is no fixed fine zone: the fine band follows the contact edge",
        }
        for key, why in meaningless.items():
            if getattr(self, key) is not None:
                raise CaseError(f"numerics.{key}", f"has no meaning with grid = 'edge' ({why})")
        if self.pressure_order == 2:
            raise CaseError("numerics.pressure_order", "must be 1 with grid = 'edge' (linear "
                            "pressure: quadratic interpolation traps the edge at nodes)")

    def __post_init__(self) -> None:
        _choice("numerics.method", self.method, self.METHODS)
        _choice("numerics.grid", self.grid, ("graded", "uniform", "edge"))
        if self.grid == "edge":
            self._check_edge_grid()
        for key in ("dr", "r_fine", "r_max", "drive_step"):
            v = getattr(self, key)
            if v is not None:
                object.__setattr__(self, key, _positive(f"numerics.{key}", v))
        for key in ("step_tol", "max_drive_step", "newton_tol", "profile_spacing"):
            object.__setattr__(self, key, _positive(f"numerics.{key}", getattr(self, key)))
        if self.n_points is not None:
            _integer("numerics.n_points", self.n_points, 10, 20000)
        for key in ("max_iterations", "picard_min_iterations", "picard_max_iterations"):
            _integer(f"numerics.{key}", getattr(self, key), 1)
        _interval("numerics.growth", self.growth, 1.0, 2.0)
        _interval("numerics.picard_mixing", self.picard_mixing, 0.0, 1.0, open_lo=True)
        if self.r_fine is not None and self.r_max is not None and self.r_fine > self.r_max:
            raise CaseError(
                "numerics.r_fine",
                f"must not exceed numerics.r_max ({self.r_max:g} m); got {self.r_fine:g} m",
            )
        if not isinstance(self.trace_unstable, bool):
            raise CaseError("numerics.trace_unstable", "must be true or false")
        if self.pressure_order is not None and (
            self.pressure_order not in (1, 2) or isinstance(self.pressure_order, bool)
        ):
            raise CaseError("numerics.pressure_order", f"must be 1 or 2; got {self.pressure_order!r}")


@dataclass(frozen=True)
class FemSettings:
    """Settings of the finite-element model (``[fem]``), SI. See README.

    ``None`` means "chosen automatically from the case".
    """

    poisson: float = 0.3
    counterface: str = "flat"  # flat (rigid) | sphere (identical sphere, mirror symmetry)
    relaxation: str = "proportional"  # proportional | shear (bulk modulus does not relax)
    holder: str = "equator"  # rigid frictionless plate at the equatorial plane
    pole_element_size: float = 2e-9  #: m, element edge at the pole and over fine_radius
    fine_radius: float | None = None  #: m, surface zone kept at pole_element_size
    growth: float = 0.3  # size-field slope: element size grows by this per m of distance
    max_element_size: float | None = None  #: m, default R_s / 20
    refinements: int = 0  # uniform refinements of the graded mesh
    sphere_radius: float | None = None  #: m, default from the geometry
    method: str = "local"  # local (contact-local block) | condensed (whole surface) | newton (full)
    local_gap: float | None = None  #: m, nonlinear block: gap within this of the smallest (3 z0)
    far_tol: float = 1e-7  # far-field lag of the local block converged to far_tol * z0
    gap_tol: float = 0.05  # largest relative change of a surface gap per step
    max_drive_step: float = 0.125e-9  #: m of h0 per step
    newton_tol: float = 1e-9  # Newton converged when max |du_z| < newton_tol * z0
    max_iterations: int = 60
    surface_order: int = 8  # Gauss order on surface facets
    mesh: str = "uniform"  # uniform (pole zone) | edge (plus a fine band following the edge)
    band_element_size: float | None = None  #: m, edge band elements (default min(pole/2, x_edge))
    band_width: float | None = None  #: m, band half-width (default max(32 band, 8 pole elements))

    METHODS = ("local", "condensed", "newton")

    def __post_init__(self) -> None:
        nu = _number("fem.poisson", self.poisson, "a number in [0, 0.5)")
        if not 0.0 <= nu < 0.5:
            raise CaseError("fem.poisson", f"must be in [0, 0.5); got {nu:g}")
        _choice("fem.counterface", self.counterface, ("flat", "sphere"))
        _choice("fem.relaxation", self.relaxation, ("proportional", "shear"))
        _choice("fem.holder", self.holder, ("equator",))
        _choice("fem.method", self.method, self.METHODS)
        _choice("fem.mesh", self.mesh, ("uniform", "edge"))
        if self.mesh == "edge" and (self.relaxation != "proportional" or self.method == "newton"):
            raise CaseError("fem.mesh", "'edge' needs relaxation = 'proportional' and method "
                            "'local' or 'condensed' (its state transfer is surface-only)")
        for key in ("band_element_size", "band_width"):
            _optional_positive(f"fem.{key}", getattr(self, key))
        for key in ("pole_element_size", "max_drive_step", "newton_tol", "far_tol"):
            _positive(f"fem.{key}", getattr(self, key))
        for key in ("fine_radius", "max_element_size", "sphere_radius", "local_gap"):
            _optional_positive(f"fem.{key}", getattr(self, key))
        _interval("fem.growth", self.growth, 0.02, 1.0)
        _interval("fem.gap_tol", self.gap_tol, 0.0, 1.0, open_lo=True)
        for key, lo, hi in (("refinements", 0, 3), ("max_iterations", 1, 10000),
                            ("surface_order", 2, 20)):
            _integer(f"fem.{key}", getattr(self, key), lo, hi)


def _check_keys(section: str, d: Any, allowed: tuple[str, ...]) -> None:
    if not isinstance(d, dict):
        raise CaseError(section, f"must be a table, got {type(d).__name__}")
    for key in d:
        if key not in allowed:
            hint = difflib.get_close_matches(key, allowed, n=1)
            extra = f"; did you mean {hint[0]!r}?" if hint else f"; allowed: {', '.join(allowed)}"
            raise CaseError(f"{section}.{key}", f"unknown key{extra}")


def _dataclass_from_dict(cls, section: str, d: dict):
    names = tuple(f.name for f in dataclasses.fields(cls))
    _check_keys(section, d, names)
    return cls(**d)


SECTIONS = ("geometry", "forces", "material", "drive", "cantilever", "numerics", "fem")
DRIVE_KEYS = ("kind", "start", "turn", "speed", "points")
MATERIAL_KEYS = ("E", "E_inf", "E_0", "tau", "terms", "power_coefficient", "power_exponent")


# -- the case -----------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """A complete, validated problem statement (SI units).

    Build it with :func:`load_case`, :meth:`from_dict` or
    :func:`default_case`; derive variants with :meth:`with_overrides`.
    """

    geometry: Geometry
    forces: VanDerWaals
    material: Material
    drive: Drive
    numerics: Numerics = field(default_factory=Numerics)
    fem: FemSettings = field(default_factory=FemSettings)
    #: the probe's spring (``[cantilever]``); None = rigid drive of h0
    cantilever: Cantilever | None = None

    def __post_init__(self) -> None:
        _positive("forces.hamaker", self.forces.hamaker)
        _positive("forces.z0", self.forces.z0)
        mat, drive = self.material, self.drive
        if mat.is_power_law:
            if drive.is_static:
                raise CaseError("drive.kind", "'static' has no meaning for power-law creep "
                                "(E_inf = 0: there is no relaxed limit); use a timed drive")
            if mat.power_fit is None or mat.power_fit.t_end != drive.duration:
                object.__setattr__(self, "material", mat.fitted(drive.duration))
        if drive.is_load:
            # the deepest h0 a solver must resolve: Hertz at the largest load with the
            # most compliant modulus (the series' E_inf), JKR-padded by the solvers
            f_max = max(0.0, max(f for _, f in drive.points))
            depth = (3 * f_max * self.radius / (2 * self.material.E_inf)) ** (2 / 3) / self.radius
            object.__setattr__(self, "drive", drive.with_depth(depth))
        if self.cantilever is not None and self.numerics.trace_unstable and drive.is_static:
            raise CaseError("numerics.trace_unstable",
                            "is not available with [cantilever] (the static path under a "
                            "spring is traced as stable states and jumps only)")

    # -- derived quantities (never stored twice) ---------------------------
    @property
    def radius(self) -> float:
        return self.geometry.radius

    @property
    def work_of_adhesion(self) -> float:
        return self.forces.work_of_adhesion

    @property
    def is_constrained(self) -> bool:
        """True when h0 is not the drive itself: a cantilever spring or load control."""
        return self.cantilever is not None or self.drive.is_load

    # -- (de)serialization --------------------------------------------------
    @classmethod
    def from_dict(cls, d: dict) -> Case:
        _check_keys("case", d, SECTIONS)
        for name in ("geometry", "forces", "material", "drive"):
            if name not in d:
                raise CaseError(name, "section is required")
        forces_d = d["forces"]
        _check_keys("forces", forces_d, ("hamaker", "z0"))
        for key in ("hamaker", "z0"):
            if key not in forces_d:
                raise CaseError(f"forces.{key}", "is required")
        _check_keys("drive", d["drive"], DRIVE_KEYS)
        drive_d = dict(d["drive"])
        return cls(
            geometry=Geometry.from_dict(d["geometry"]),
            forces=VanDerWaals(
                _positive("forces.hamaker", forces_d["hamaker"]),
                _positive("forces.z0", forces_d["z0"]),
            ),
            material=Material.from_dict(d["material"]),
            drive=Drive(**drive_d),
            numerics=_dataclass_from_dict(Numerics, "numerics", d.get("numerics", {})),
            fem=_dataclass_from_dict(FemSettings, "fem", d.get("fem", {})),
            cantilever=(Cantilever.from_dict(d["cantilever"]) if "cantilever" in d else None),
        )

    def to_dict(self) -> dict:
        """Nested dict of the full resolved case (TOML/JSON-able)."""
        numerics = {k: v for k, v in dataclasses.asdict(self.numerics).items() if v is not None}
        fem = {k: v for k, v in dataclasses.asdict(self.fem).items() if v is not None}
        out = {
            "geometry": self.geometry.to_dict(),
            "forces": {"hamaker": self.forces.hamaker, "z0": self.forces.z0},
            "material": self.material.to_dict(),
            "drive": self.drive.to_dict(),
            "numerics": numerics,
            "fem": fem,
        }
        if self.cantilever is not None:
            out["cantilever"] = self.cantilever.to_dict()
        return out

    def with_overrides(self, overrides: dict[str, Any]) -> Case:
        """New case with dotted-key overrides, e.g. ``{"drive.speed": 2e-6}``.

        A section may also be replaced whole: ``{"material": {"E": 1e9}}``.
        All overrides are applied before the result is validated, so that
        a form can be switched with several keys at once:

        - material: ``E`` makes the body elastic; ``E_inf``/``E_0``/``tau``
          on an elastic body start a standard linear solid from
          ``E_inf = E`` (give the missing keys too); ``terms`` switches to
          the terms form keeping ``E_0``.
        - geometry: ``radius`` replaces ``radius_1``/``radius_2`` and vice
          versa.
        - drive: ``kind`` drops the keys the new kind does not take
          (unless they are overridden too); ``points`` alone implies
          ``kind = "path"``.
        """
        d = self.to_dict()
        given: set[str] = set()
        for key, value in overrides.items():
            parts = key.split(".")
            if parts[0] not in SECTIONS:
                hint = difflib.get_close_matches(parts[0], SECTIONS, n=1)
                extra = f"; did you mean {hint[0]!r}?" if hint else f"; sections: {', '.join(SECTIONS)}"
                raise CaseError(key, "unknown section" + extra)
            if len(parts) == 1:
                d[parts[0]] = value
                given.add(parts[0])
                continue
            if len(parts) != 2 or not parts[1]:
                raise CaseError(key, "override keys look like section.key")
            section, name = parts
            given.add(key)
            if not isinstance(d.get(section), dict):
                d[section] = {}
            if section == "material" and name in MATERIAL_KEYS:
                d["material"] = _override_material(d["material"], name, value)
            elif section == "geometry" and name in ("radius", "radius_1", "radius_2"):
                if name == "radius":
                    d["geometry"] = {"radius": value}
                else:
                    d["geometry"].pop("radius", None)
                    d["geometry"][name] = value
            else:
                d[section][name] = value
        if isinstance(d.get("material"), dict):
            d["material"] = _finish_material(d["material"])
        if isinstance(d.get("drive"), dict) and "drive" not in given:
            d["drive"] = _finish_drive(d["drive"], given)
        return Case.from_dict(d)

    def fingerprint(self) -> str:
        """Stable hash of the resolved case (for caching and sweeps)."""
        import hashlib
        import json

        text = json.dumps(self.to_dict(), sort_keys=True, default=float)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _override_material(current: dict, name: str, value: Any) -> dict:
    """Apply one material override, switching the form where needed.

    Missing keys of a new form are left as ``None`` placeholders and
    reported by :func:`_finish_material` once every override is in.
    """
    if name == "E":
        return {"E": value}
    if name == "terms":
        return {"E_0": current.get("E_0", current.get("E")), "terms": value}
    if name in ("power_coefficient", "power_exponent"):  # -> power law, keeping E_0
        out = {k: current[k] for k in ("power_coefficient", "power_exponent") if k in current}
        out["E_0"] = current.get("E_0", current.get("E"))
        out.setdefault("power_coefficient", None)
        out.setdefault("power_exponent", None)
        out[name] = value
        return out
    if "power_coefficient" in current and name in ("E_inf", "tau"):
        current = {"E_0": current.get("E_0")}
    out = dict(current)
    if "E" in out:  # elastic -> SLS: start from E as E_inf
        out = {"E_inf": out["E"], "E_0": None, "tau": None}
    elif "terms" in out and name in ("E_inf", "tau"):
        terms = out["terms"]
        if isinstance(terms, list) and len(terms) == 1 and isinstance(terms[0], dict):
            # one creep term -> the equivalent SLS, then override
            e0, e1 = out.get("E_0"), terms[0].get("E")
            try:
                e_inf = 1.0 / (1.0 / float(e0) + 1.0 / float(e1))
            except (TypeError, ValueError, ZeroDivisionError):
                e_inf = None
            out = {"E_inf": e_inf, "E_0": e0, "tau": terms[0].get("tau")}
    out[name] = value
    return out


def _finish_material(d: dict) -> dict:
    for key in ("power_coefficient", "power_exponent"):
        if key in d and d[key] is None:
            raise CaseError(f"material.{key}", "is required when switching to power-law creep "
                            "(give power_coefficient and power_exponent)")
    missing = [k for k in ("E_inf", "E_0", "tau") if k in d and d[k] is None]
    if missing:
        raise CaseError(
            f"material.{missing[0]}",
            "is required when switching to a viscoelastic body (give E_inf, E_0 and tau, "
            "e.g. --set material.E_0=1e10 --set material.tau=1e-3)",
        )
    return d


def _finish_drive(d: dict, given: set[str]) -> dict:
    """Drop keys that a drive kind switched by an override does not take."""
    d = dict(d)
    if "drive.points" in given and "drive.kind" not in given and d.get("kind") != "load":
        d["kind"] = "path"
    kind = d.get("kind")
    keep = {"path": ("points",), "load": ("points",), "static": ("start", "turn"),
            "triangle": ("start", "turn", "speed")}
    if isinstance(kind, str) and kind in keep:
        for key in ("start", "turn", "speed", "points"):
            if key in d and key not in keep[kind] and f"drive.{key}" not in given:
                del d[key]
    return d


def load_case(source: str | Path | None = None, overrides: dict[str, Any] | None = None) -> Case:
    """Read and validate a case from a TOML file (``None``: the default case)."""
    if source is None:
        d = tomllib.loads(DEFAULT_CASE_TOML)
    else:
        path = Path(source)
        try:
            text = path.read_text(encoding="utf-8")  # TOML is UTF-8
        except OSError as exc:
            raise CaseError("", f"cannot read case file {path}: {exc.strerror}") from None
        except UnicodeDecodeError as exc:
            raise CaseError(
                "", f"{path} is not a text (UTF-8) TOML file: byte {exc.start} cannot be decoded"
            ) from None
        try:
            d = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise CaseError("", f"{path} is not valid TOML: {exc}") from None
    case = Case.from_dict(d)
    return case.with_overrides(overrides) if overrides else case


def default_case() -> Case:
    """The embedded default: docs/model.md §8 case 3 at 1 um/s."""
    return load_case(None)
