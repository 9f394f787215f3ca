"""Each solver owns its settings: renamed keys still work, checks run at load."""

from __future__ import annotations

import dataclasses
import logging
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fem.settings import FemSettings, resolve
from halfspace.settings import Numerics
from vecontact.case import default_case, load_case
from vecontact.errors import CaseError
from vecontact.solvers import CORE_SECTIONS, SOLVERS, SolverEntry, get, sections

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def said(caplog, monkeypatch):
    """The deprecation messages logged (each is said once per process: reset it)."""
    import vecontact.validate as validate

    monkeypatch.setattr(validate, "_said", set())
    caplog.set_level(logging.WARNING, logger="vecontact.deprecation")
    return lambda: [r.getMessage() for r in caplog.records if r.name == "vecontact.deprecation"]


def _toml(tmp_path: Path, extra: str) -> Path:
    from vecontact.case import DEFAULT_CASE_TOML

    path = tmp_path / "case.toml"
    path.write_text(DEFAULT_CASE_TOML + extra, encoding="utf-8")
    return path


# -- the registry -------------------------------------------------------------
def test_every_solver_section_is_a_case_section_with_its_own_settings():
    assert sections() == CORE_SECTIONS + tuple(e.section for e in SOLVERS.values())
    case = default_case()
    assert case.numerics == Numerics() and case.fem == FemSettings()
    assert get("halfspace").settings_class() is Numerics
    assert get("fem").settings_class() is FemSettings
    # compare shares runs over the sections a solver ignores: the other solver's
    assert get("halfspace").ignored() == ("fem",) and get("fem").ignored() == ("numerics",)


def test_a_registered_solver_gets_its_section_in_the_case(monkeypatch):
    @dataclasses.dataclass(frozen=True)
    class Toy:
        order: int = 1

    import types

    module = types.ModuleType("toy_settings")
    module.Toy = Toy
    monkeypatch.setitem(sys.modules, "toy_settings", module)
    monkeypatch.setitem(SOLVERS, "toy", SolverEntry(name="toy", module="toy_settings",
                                                    section="toy", settings="toy_settings:Toy"))
    case = default_case().with_overrides({"toy.order": 2})
    assert case.settings("toy") == Toy(order=2) and case.to_dict()["toy"] == {"order": 2}
    # the existing solvers ignore the new section: their fingerprints do not move
    assert get("halfspace").ignored() == ("fem", "toy")
    from vecontact.case import fingerprint

    assert fingerprint(case, "halfspace") == fingerprint(default_case(), "halfspace")
    with pytest.raises(CaseError) as info:
        default_case().with_overrides({"toy.degree": 2})
    assert info.value.field == "toy.degree"


def test_the_core_loads_a_case_without_the_solvers():
    code = ("import sys; from vecontact.case import default_case; c = default_case(); "
            "c.fem; c.numerics; "
            "print(any(m in sys.modules for m in ('skfem', 'meshio', 'halfspace.solver', "
            "'fem.solver')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}, check=True)
    assert out.stdout.strip() == "False"


def test_an_unimportable_scikit_fem_is_one_line_naming_it(tmp_path):
    fake = tmp_path / "skfem"
    fake.mkdir()
    (fake / "__init__.py").write_text('raise ImportError("libfake.so: cannot open")\n')
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    for command in (["fem"], ["mesh"], ["sweep", "--solver", "fem"]):
        out = subprocess.run([sys.executable, "-m", "vecontact", *command, "--out",
                              str(tmp_path / "out")], capture_output=True, text=True, env=env)
        assert out.returncode == 1, (command, out.stderr)
        assert "Traceback" not in out.stderr, command
        assert "scikit-fem" in out.stderr and len(out.stderr.strip().splitlines()) == 1, command
    # the half-space side does not need it
    out = subprocess.run([sys.executable, "-m", "vecontact", "case", "--set",
                          "numerics.step_tol=1e-11"], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr


# -- renamed keys -------------------------------------------------------------
def test_fem_growth_is_read_as_size_slope(said, tmp_path):
    new = default_case().with_overrides({"fem.size_slope": 0.5})
    assert said() == []
    old = default_case().with_overrides({"fem.growth": 0.5})
    assert said() == ["fem.growth is deprecated; use fem.size_slope"]
    from_file = load_case(_toml(tmp_path, "[fem]\ngrowth = 0.5\n"))
    # equal cases are equal solver input: the same mesh, so the same numbers
    assert old == new == from_file
    assert resolve(old).spec == resolve(new).spec and resolve(new).spec.growth == 0.5
    with pytest.raises(CaseError, match="give only one") as info:
        load_case(_toml(tmp_path, "[fem]\ngrowth = 0.5\nsize_slope = 0.5\n"))
    assert info.value.field == "fem.growth"


def test_fem_method_newton_is_read_as_full(said, tmp_path):
    old = load_case(_toml(tmp_path, '[fem]\nmethod = "newton"\n'))
    assert said() == ['fem.method = "newton" is deprecated; use fem.method = "full"']
    assert old.fem.method == "full"
    assert old == default_case().with_overrides({"fem.method": "full"})
    assert default_case().with_overrides({"fem.method": "newton"}) == old


def test_numerics_profile_spacing_is_carried_over_to_the_fem(said, tmp_path):
    old = load_case(_toml(tmp_path, "[numerics]\nprofile_spacing = 1e-9\n"))
    assert old.fem.profile_spacing == 1e-9 and old.numerics.profile_spacing == 1e-9
    assert any("use fem.profile_spacing" in m for m in said())
    # an override of the old key on a loaded case still reaches the FEM
    over = default_case().with_overrides({"numerics.profile_spacing": 1e-9})
    assert over == old
    # the FEM's own key, given, wins and says nothing
    own = load_case(_toml(tmp_path, "[numerics]\nprofile_spacing = 1e-9\n"
                                    "[fem]\nprofile_spacing = 3e-9\n"))
    assert own.fem.profile_spacing == 3e-9 and own.numerics.profile_spacing == 1e-9
    # the written case is read back as itself, without a message
    said_before = len(said())
    assert type(old).from_dict(old.to_dict()) == old and len(said()) == said_before


def test_the_cli_prints_the_deprecation_on_stderr_and_runs(tmp_path):
    out = subprocess.run([sys.executable, "-m", "vecontact", "case", "--solver", "fem",
                          "--set", "fem.growth=0.5"], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0
    assert out.stderr.count("fem.growth is deprecated; use fem.size_slope") == 1
    assert '"size_slope": 0.5' in out.stdout and '"growth": 0.5' not in out.stdout


# -- checks at load time ------------------------------------------------------
@pytest.mark.parametrize(("solver", "overrides", "field"), [
    # the pole element must resolve the force range (fem.settings, was solve time)
    ("fem", {"fem.pole_element_size": 3e-9}, "fem.pole_element_size"),
    ("fem", {"fem.fine_radius": 4e-9}, "fem.fine_radius"),
    ("fem", {"fem.max_element_size": 1e-5}, "fem.max_element_size"),
    ("fem", {"fem.sphere_radius": 2e-5}, "fem.sphere_radius"),
    ("fem", {"geometry.radius_1": 1e-5, "geometry.radius_2": 2e-5}, "fem.counterface"),
    # the half-space grid (halfspace.model, was solve time)
    ("halfspace", {"numerics.dr": 1e-7}, "numerics.dr"),
    ("halfspace", {"numerics.grid": "edge", "numerics.dr": 1e-7}, "numerics.dr"),
    ("halfspace", {"numerics.dr": 1e-12}, "numerics.dr"),
    ("halfspace", {"cantilever.spring_constant": 1.0, "numerics.method": "picard"},
     "numerics.method"),
    ("halfspace", {"cantilever.spring_constant": 1.0, "drive.kind": "static",
                   "numerics.trace_unstable": True}, "numerics.trace_unstable"),
])
def test_a_combination_the_solver_refuses_fails_at_load(solver, overrides, field):
    case = default_case().with_overrides(overrides)  # each section alone is valid
    with pytest.raises(CaseError) as info:
        case.check(solver)
    assert info.value.field == field
    with pytest.raises(CaseError) as info:
        load_case(None, overrides, solver=solver)
    assert info.value.field == field


@pytest.mark.parametrize(("overrides", "field"), [
    ({"numerics.grid": "uniform", "numerics.r_max": 1e-6}, "numerics.r_max"),
    ({"numerics.n_points": 100}, "numerics.n_points"),
])
def test_a_combination_within_a_section_fails_when_the_case_is_built(overrides, field):
    with pytest.raises(CaseError) as info:
        default_case().with_overrides(overrides)
    assert info.value.field == field


@pytest.mark.parametrize(("overrides", "refuses", "accepts"), [
    ({"fem.pole_element_size": 3e-9}, "fem", "halfspace"),
    ({"numerics.dr": 1e-7}, "halfspace", "fem"),
])
def test_the_other_solvers_checks_do_not_refuse_a_case(overrides, refuses, accepts):
    # a mesh the FEM refuses is no concern of the half space (and the other way round)
    case = default_case().with_overrides(overrides)
    with pytest.raises(CaseError) as info:
        case.check(refuses)  # the case is really one that a solver refuses ...
    assert info.value.field == next(iter(overrides))
    assert case.check(accepts) is case  # ... and the other solver takes it as it is


@pytest.mark.parametrize(("command", "field"), [
    (["case", "--solver", "fem", "--set", "fem.pole_element_size=3e-9"], "fem.pole_element_size"),
    (["case", "--set", "numerics.dr=1e-7"], "numerics.dr"),
    (["sweep", "--dry-run", "--solver", "fem", "--set", "fem.fine_radius=4e-9"],
     "fem.fine_radius"),
    (["sweep", "--dry-run", "--set", "numerics.dr=1e-7"], "numerics.dr"),
])
def test_case_and_sweep_dry_run_refuse_it_with_exit_2(command, field, capsys, tmp_path):
    from vecontact.cli import main

    if command[0] == "sweep":
        command = [*command, "--out", str(tmp_path / "out")]
    assert main(command) == 2
    err = capsys.readouterr().err
    assert field in err and len(err.strip().splitlines()) == 1


# -- one fingerprint ----------------------------------------------------------
def test_the_cache_and_sweep_keys_are_the_fingerprint_without_ignored_sections():
    from compare.runner import _key
    from sweep.spec import case_key
    from vecontact.case import fingerprint

    case = default_case()
    fem_only = case.with_overrides({"fem.poisson": 0.25})
    half_only = case.with_overrides({"numerics.step_tol": 1e-11})
    assert fingerprint(case) == case.fingerprint() != fem_only.fingerprint()
    # a solver's key ignores exactly the sections its registry entry ignores
    assert case_key(fem_only, "halfspace") == case_key(case, "halfspace")
    assert _key("halfspace", fem_only) == _key("halfspace", case)
    assert case_key(half_only, "fem") == case_key(case, "fem")
    assert case_key(half_only, "halfspace") != case_key(case, "halfspace")
    assert case_key(fem_only, "fem") != case_key(case, "fem")
    assert _key("fem", half_only) == _key("fem", case) != _key("halfspace", case)


def test_an_old_sweep_store_is_refused_with_a_clear_message(tmp_path):
    import json

    from sweep.spec import KEY_SCHEME
    from sweep.store import SweepStore

    store = SweepStore(tmp_path)
    store.records_dir.mkdir(parents=True)
    record = {"key": "0123456789abcdef", "status": "ok", "vecontact_version": "0.1.0"}
    (store.records_dir / "0123456789abcdef.json").write_text(json.dumps(record))
    with pytest.raises(CaseError, match="older vecontact.*new --out folder") as info:
        store.load_records()
    assert info.value.field == "--out"
    record["key_scheme"] = KEY_SCHEME  # a record of this scheme is read
    (store.records_dir / "0123456789abcdef.json").write_text(json.dumps(record))
    assert list(store.load_records()) == ["0123456789abcdef"]


def test_the_half_space_model_has_only_declared_attributes():
    from halfspace.grids import build_model
    from halfspace.model import Model

    model = build_model(default_case())
    declared = {f.name for f in dataclasses.fields(Model)}
    assert set(vars(model)) == declared
    scaled = model.scaled(2.0)  # derived arrays follow the stretched grid
    assert set(vars(scaled)) == declared
    assert scaled.undeformed_all[-1] == 4.0 * model.undeformed_all[-1]


def test_meshes_depends_on_nothing_of_the_fem():
    # the FEM owns the mesh settings ([fem] -> MeshSpec); meshes only builds meshes
    code = ("import sys, meshes, meshes.graded, meshes.io, meshes.quality; "
            "print(sorted(m for m in sys.modules if m == 'fem' or m.startswith('fem.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}, check=True)
    assert out.stdout.strip() == "[]"
    assert not (ROOT / "meshes" / "cli.py").exists()


def test_every_valid_method_name_has_its_solve():
    """``numerics.method`` is validated by the settings (which import no solver) and
    dispatched by halfspace.solver.METHODS: the two lists are one list."""
    from halfspace.settings import Numerics
    from halfspace.solver import METHODS

    assert tuple(METHODS) == Numerics.METHODS
