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
from vecontact.validate import check_keys as _check_keys
from vecontact.validate import number as _number
from vecontact.validate import positive as _positive

__all__ = [
    "Cantilever",
    "Case",
    "CreepTerm",
    "DEFAULT_CASE_TOML",
    "CORE_SECTIONS",
    "Geometry",
    "Material",
    "default_case",
    "fingerprint",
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


#: the sections of the case itself; each solver adds its settings section (vecontact.solvers)
CORE_SECTIONS = ("geometry", "forces", "material", "drive", "cantilever")


def sections() -> tuple[str, ...]:
    """Every section a case file may have: the core ones, then each solver's."""
    from vecontact.solvers import SOLVERS

    return CORE_SECTIONS + tuple(e.section for e in SOLVERS.values())


def __getattr__(name: str):
    # the solvers' settings classes, kept importable from here (moved to the solvers)
    from vecontact.solvers import SOLVERS

    if name == "SECTIONS":
        return sections()
    for entry in SOLVERS.values():
        if entry.settings.rpartition(":")[2] == name:
            return entry.settings_class()
    raise AttributeError(f"module 'vecontact.case' has no attribute {name!r}")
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
    #: the probe's spring (``[cantilever]``); None = rigid drive of h0
    cantilever: Cantilever | None = None
    #: each solver's settings section as ``((section, settings), ...)`` in the
    #: order of :data:`vecontact.solvers.SOLVERS` (defaults filled in); read
    #: one as ``case.<section>``, e.g. ``case.numerics``, ``case.fem``
    solver_settings: tuple[tuple[str, Any], ...] = ()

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
        object.__setattr__(self, "solver_settings", _complete_settings(self.solver_settings))

    def __getattr__(self, name: str) -> Any:
        # a solver's settings section (only reached when no field has the name)
        settings = self.__dict__.get("solver_settings")
        if settings is not None and not name.startswith("_"):
            for section, value in settings:
                if section == name:
                    return value
        raise AttributeError(f"'Case' object has no attribute {name!r}")

    def check(self, solver: str) -> Case:
        """The case itself after the whole-case checks of ``solver``.

        A solver's checks that need the whole case (its grid or mesh
        against the geometry, the force range and the drive) run here,
        before any work: CaseError names the field. ``solve`` makes the
        same checks, so skipping this only finds the error later.
        """
        from vecontact.solvers import get

        get(solver).check(self)
        return self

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
        _check_keys("case", d, sections())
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
            cantilever=(Cantilever.from_dict(d["cantilever"]) if "cantilever" in d else None),
            solver_settings=_read_settings(d),
        )

    def to_dict(self) -> dict:
        """Nested dict of the full resolved case (TOML/JSON-able)."""
        out = {
            "geometry": self.geometry.to_dict(),
            "forces": {"hamaker": self.forces.hamaker, "z0": self.forces.z0},
            "material": self.material.to_dict(),
            "drive": self.drive.to_dict(),
        }
        for section, settings in self.solver_settings:
            out[section] = {k: v for k, v in dataclasses.asdict(settings).items() if v is not None}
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
            known = sections()
            if parts[0] not in known:
                hint = difflib.get_close_matches(parts[0], known, n=1)
                extra = f"; did you mean {hint[0]!r}?" if hint else f"; sections: {', '.join(known)}"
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
                d[section][_new_name(section, name)] = value
        _carry_over(d, overrides)
        if isinstance(d.get("material"), dict):
            d["material"] = _finish_material(d["material"])
        if isinstance(d.get("drive"), dict) and "drive" not in given:
            d["drive"] = _finish_drive(d["drive"], given)
        return Case.from_dict(d)

    def fingerprint(self) -> str:
        """Stable hash of the whole resolved case (:func:`fingerprint`)."""
        return fingerprint(self)


def fingerprint(case: Case, solver: str | None = None, *, salt: str = "",
                length: int = 16) -> str:
    """The one hash of a resolved case: hex digits of SHA-256 of its JSON form.

    Without ``solver`` and ``salt``: the whole :meth:`Case.to_dict`
    (:meth:`Case.fingerprint`). With ``solver``: the case as that solver
    reads it, without the sections its registry entry ignores, so that
    cases differing only there share the hash (the compare run cache, the
    sweep store's case keys); ``salt`` (e.g. the package version) is
    hashed with it.
    """
    import hashlib
    import json

    d = case.to_dict()
    text = json.dumps(d, sort_keys=True, default=float) if solver is None else ""
    if solver is not None:
        from vecontact.solvers import get

        for section in get(solver).ignores:
            d.pop(section, None)
        text = json.dumps(d, sort_keys=True, default=float) + f"|{solver}"
    if salt:
        text += f"|{salt}"
    return hashlib.sha256(text.encode()).hexdigest()[:length]


def _read_settings(d: dict) -> tuple[tuple[str, Any], ...]:
    """Each solver's settings from its section of the case dict ``d``.

    A key another section has taken over (``Settings.INHERITS = {"other.key":
    "key"}``) is carried over when this section does not give it, with a
    deprecation message naming the new key.
    """
    from vecontact.solvers import SOLVERS
    from vecontact.validate import deprecated, settings_from_dict

    out = []
    for entry in SOLVERS.values():
        cls = entry.settings_class()
        own = dict(d.get(entry.section, {})) if isinstance(d.get(entry.section), dict) \
            else d.get(entry.section, {})
        for source, key in getattr(cls, "INHERITS", {}).items():
            section, _, name = source.partition(".")
            other = d.get(section)
            if isinstance(own, dict) and isinstance(other, dict) and name in other \
                    and key not in own:
                deprecated(f"{source} as a setting of [{entry.section}]",
                           f"{entry.section}.{key}", f"carried over: {other[name]!r}")
                own[key] = other[name]
        out.append((entry.section, settings_from_dict(cls, entry.section, own)))
    return tuple(out)


def _settings_class(section: str):
    from vecontact.solvers import by_section

    entry = by_section().get(section)
    return entry.settings_class() if entry is not None else None


def _new_name(section: str, name: str) -> str:
    """The current name of a (possibly renamed) key of a solver section."""
    from vecontact.validate import deprecated

    new = getattr(_settings_class(section), "RENAMED", {}).get(name)
    if new is None:
        return name
    deprecated(f"{section}.{name}", f"{section}.{new}")
    return new


def _carry_over(d: dict, overrides: dict[str, Any]) -> None:
    """An override of a key another section inherits (``INHERITS``) sets it there too."""
    from vecontact.solvers import SOLVERS
    from vecontact.validate import deprecated

    for entry in SOLVERS.values():
        for source, key in getattr(entry.settings_class(), "INHERITS", {}).items():
            target = f"{entry.section}.{key}"
            if source in overrides and target not in overrides \
                    and isinstance(d.get(entry.section), dict):
                deprecated(f"{source} as a setting of [{entry.section}]", target,
                           f"carried over: {overrides[source]!r}")
                d[entry.section][key] = overrides[source]


def _complete_settings(given: Any) -> tuple[tuple[str, Any], ...]:
    """``given`` in registry order, each missing section at its defaults."""
    from vecontact.solvers import SOLVERS

    given = dict(given)
    out = []
    for entry in SOLVERS.values():
        cls = entry.settings_class()
        value = given.pop(entry.section, None)
        if value is None:
            value = cls()
        elif not isinstance(value, cls):
            raise CaseError(entry.section, f"must be a {cls.__name__}, got {type(value).__name__}")
        out.append((entry.section, value))
    if given:
        raise CaseError(next(iter(given)), "is not the settings section of any solver")
    return tuple(out)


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


def load_case(source: str | Path | None = None, overrides: dict[str, Any] | None = None,
              *, solver: str | None = None) -> Case:
    """Read and validate a case from a TOML file (``None``: the default case).

    With ``solver``, also the whole-case checks of that solver
    (:meth:`Case.check`).
    """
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
    case = case.with_overrides(overrides) if overrides else case
    return case.check(solver) if solver is not None else case


def default_case() -> Case:
    """The embedded default: docs/model.md §8 case 3 at 1 um/s."""
    return load_case(None)
