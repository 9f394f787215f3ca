"""The case: one validated problem statement that every solver takes.

A case is read from TOML (see docs/interface.md); unknown sections or keys are
errors with the closest valid name suggested. All fields are SI. This module
holds the case itself, its dict/TOML layer and the overrides; each section has
its own module: :mod:`vecontact.geometry`, :mod:`vecontact.material` (the
modulus convention and the creep laws), :mod:`vecontact.drive`,
:mod:`vecontact.cantilever`, the force law in :mod:`forces`, and each solver's
settings in the solver (:mod:`vecontact.solvers`, :mod:`vecontact.settings`).
The names are re-exported here (``from vecontact.case import Material``).
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from forces import VanDerWaals
from vecontact.cantilever import Cantilever
from vecontact.drive import RETRACT_CAP_FACTOR, Drive, retract_estimate
from vecontact.errors import CaseError
from vecontact.geometry import Geometry
from vecontact.material import MATERIAL_KEYS, CreepTerm, Material, finish_material, override_material
from vecontact.probe import PROBE_KEYS, SHAPE_KEYS, Probe
from vecontact.sample import Sample
from vecontact.settings import carry_over, complete_settings, new_name, read_settings
from vecontact.solvers import get, sections
from vecontact.validate import check_keys, positive

if TYPE_CHECKING:  # the built-in solvers' settings, for the types of Case.numerics and Case.fem
    from fem.settings import FemSettings
    from halfspace.settings import Numerics

__all__ = [
    "DEFAULT_CASE_TOML",
    "MATERIAL_KEYS",
    "Cantilever",
    "Case",
    "CreepTerm",
    "Geometry",
    "Material",
    "Probe",
    "Sample",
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

#: the keys of the ``[drive]`` section (vecontact.drive.Drive)
DRIVE_KEYS = ("kind", "start", "turn", "speed", "points", "retract", "max_retract")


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
    #: a layer on a rigid base (``[sample]``); None = today's sample (the half
    #: space, or the FEM's finite sphere)
    sample: Sample | None = None
    #: each solver's settings section as ``((section, settings), ...)`` in the
    #: order of :data:`vecontact.solvers.SOLVERS` (defaults filled in); read
    #: one with :meth:`settings` (or :attr:`numerics`, :attr:`fem`)
    solver_settings: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        positive("forces.hamaker", self.forces.hamaker)
        positive("forces.z0", self.forces.z0)
        mat, drive = self.material, self.drive
        if drive.until_separated:
            if drive.max_retract is None and mat.is_power_law:
                raise CaseError("drive.max_retract", "is required with power-law creep (E_inf "
                                "= 0: no relaxed JKR estimate of the separation); give it in m")
            delay = (mat.E_0 / mat.E_inf) ** (2 / 3)  # the viscoelastic delay, at most
            drive = drive.with_cap(RETRACT_CAP_FACTOR * delay * self.retract_estimate
                                   + 10 * self.forces.z0)
            object.__setattr__(self, "drive", drive)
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
        object.__setattr__(self, "solver_settings", complete_settings(self.solver_settings))

    def settings(self, section: str) -> Any:
        """The settings of the solver section ``section``, e.g. ``"numerics"``.

        A dataclass of the solver's (:meth:`vecontact.solvers.SolverEntry.settings_class`).
        """
        for name, value in self.solver_settings:
            if name == section:
                return value
        known = ", ".join(name for name, _ in self.solver_settings)
        raise KeyError(f"{section!r} is not the settings section of a solver; they are: {known}")

    @property
    def numerics(self) -> Numerics:
        """The half-space solver's settings, ``[numerics]``."""
        return self.settings("numerics")

    @property
    def fem(self) -> FemSettings:
        """The finite-element solver's settings, ``[fem]``."""
        return self.settings("fem")

    def check(self, solver: str) -> Case:
        """The case itself after the whole-case checks of ``solver``.

        A solver's checks that need the whole case (its grid or mesh
        against the geometry, the force range and the drive) run here,
        before any work: CaseError names the field. ``solve`` makes the
        same checks, so skipping this only finds the error later.
        """
        checks = get(solver).checks()
        if checks is not None:
            checks(self)
        return self

    # -- derived quantities (never stored twice) ---------------------------
    @property
    def radius(self) -> float:
        return self.geometry.radius

    @property
    def work_of_adhesion(self) -> float:
        return self.forces.work_of_adhesion

    @property
    def retract_estimate(self) -> float:
        """Drive position (m: h0, or the base Z with a cantilever) at which the
        relaxed JKR contact separates (:func:`vecontact.drive.retract_estimate`,
        at E_inf; inf for power-law creep, which has no relaxed modulus)."""
        modulus = self.material.E_inf
        if modulus <= 0:
            return math.inf
        lever = self.cantilever
        return retract_estimate(self.radius, self.work_of_adhesion, modulus,
                                None if lever is None else lever.spring_constant)

    @property
    def is_constrained(self) -> bool:
        """True when h0 is not the drive itself: a cantilever spring or load control."""
        return self.cantilever is not None or self.drive.is_load

    # -- (de)serialization --------------------------------------------------
    @classmethod
    def from_dict(cls, d: dict) -> Case:
        check_keys("case", d, sections())
        for name in ("geometry", "forces", "material", "drive"):
            if name not in d:
                raise CaseError(name, "section is required")
        forces_d = d["forces"]
        check_keys("forces", forces_d, ("hamaker", "z0"))
        for key in ("hamaker", "z0"):
            if key not in forces_d:
                raise CaseError(f"forces.{key}", "is required")
        check_keys("drive", d["drive"], DRIVE_KEYS)
        drive_d = dict(d["drive"])
        return cls(
            geometry=Geometry.from_dict(d["geometry"]),
            forces=VanDerWaals(
                positive("forces.hamaker", forces_d["hamaker"]),
                positive("forces.z0", forces_d["z0"]),
            ),
            material=Material.from_dict(d["material"]),
            drive=Drive(**drive_d),
            cantilever=(Cantilever.from_dict(d["cantilever"]) if "cantilever" in d else None),
            sample=(Sample.from_dict(d["sample"]) if "sample" in d else None),
            solver_settings=read_settings(d),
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
        if self.sample is not None:
            out["sample"] = self.sample.to_dict()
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
                d["material"] = override_material(d["material"], name, value)
            elif section == "geometry" and name in ("radius", "radius_1", "radius_2"):
                shape = {k: v for k, v in d["geometry"].items() if k in PROBE_KEYS}
                if name == "radius":
                    d["geometry"] = {"radius": value, **shape}
                else:
                    d["geometry"].pop("radius", None)
                    d["geometry"][name] = value
            else:
                d[section][new_name(section, name)] = value
        carry_over(d, overrides)
        if isinstance(d.get("material"), dict):
            d["material"] = finish_material(d["material"])
        if isinstance(d.get("drive"), dict) and "drive" not in given:
            d["drive"] = _finish_drive(d["drive"], given)
        if isinstance(d.get("geometry"), dict) and "geometry" not in given:
            d["geometry"] = _finish_geometry(d["geometry"], given)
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
    d = case.to_dict()
    text = json.dumps(d, sort_keys=True, default=float) if solver is None else ""
    if solver is not None:
        for section in get(solver).ignored():
            d.pop(section, None)
        text = json.dumps(d, sort_keys=True, default=float) + f"|{solver}"
    if salt:
        text += f"|{salt}"
    return hashlib.sha256(text.encode()).hexdigest()[:length]


def _finish_drive(d: dict, given: set[str]) -> dict:
    """Drop keys that a drive kind switched by an override does not take."""
    d = dict(d)
    if "drive.points" in given and "drive.kind" not in given and d.get("kind") != "load":
        d["kind"] = "path"
    kind = d.get("kind")
    retract = ("retract", "max_retract")
    keep = {"path": ("points",), "load": ("points",), "static": ("start", "turn", *retract),
            "triangle": ("start", "turn", "speed", *retract)}
    if isinstance(kind, str) and kind in keep:
        for key in ("start", "turn", "speed", "points", *retract):
            if key in d and key not in keep[kind] and f"drive.{key}" not in given:
                del d[key]
    return d


def _finish_geometry(d: dict, given: set[str]) -> dict:
    """Drop probe keys that a probe switched by an override does not take."""
    kind = d.get("probe", "sphere")
    if "geometry.probe" not in given or kind not in SHAPE_KEYS:
        return d
    return {k: v for k, v in d.items() if k not in PROBE_KEYS[1:] or k in SHAPE_KEYS[kind]
            or f"geometry.{k}" in given}


def load_case(source: str | Path | None = None, overrides: dict[str, Any] | None = None,
              *, solver: str | None = None, optional: tuple[str, ...] = ()) -> Case:
    """Read and validate a case from a TOML file (``None``: the default case).

    With ``solver``, also the whole-case checks of that solver
    (:meth:`Case.check`). ``optional``: required sections that the file may
    leave out, taken then from the default case (the fit's ``drive``,
    which each measured curve replaces).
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
        _profile_beside(d, path)
        missing = [name for name in optional if name not in d]
        if missing:
            default = tomllib.loads(DEFAULT_CASE_TOML)
            d.update({name: default[name] for name in missing})
    case = Case.from_dict(d)
    case = case.with_overrides(overrides) if overrides else case
    return case.check(solver) if solver is not None else case


def _profile_beside(d: dict, path: Path) -> None:
    """A relative ``geometry.profile`` CSV is read from the case file's folder."""
    geometry = d.get("geometry")
    if isinstance(geometry, dict) and isinstance(geometry.get("profile"), str):
        csv = Path(geometry["profile"])
        if not csv.is_absolute():
            geometry["profile"] = str(path.parent / csv)


def default_case() -> Case:
    """The embedded default: docs/model.md §8 case 3 at 1 um/s."""
    return load_case(None)
