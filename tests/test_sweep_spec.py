"""Sweep files: points, keys, validation (no solver runs)."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from cli_helpers import run_cli

from sweep import spec as spec_mod
from sweep.cli import parse_grid
from sweep.spec import DEFAULT_SWEEP_TOML, case_key, load_sweep, parse_sweep
from vecontact.case import default_case
from vecontact.errors import CaseError


def test_default_sweep_is_model_case_7():
    spec = load_sweep()
    assert spec.solver == "halfspace" and spec.base_source == "embedded"
    assert spec.base == default_case()
    grid = dict(spec.grid)
    assert grid["forces.hamaker"] == (1e-20, 5e-20, 1e-19)
    speeds = np.array(grid["drive.speed"])
    assert len(speeds) == 12 and speeds[0] == 1e-8 and speeds[-1] == 1e-4
    np.testing.assert_allclose(speeds, np.geomspace(1e-8, 1e-4, 12), rtol=5e-6)  # 6 digits
    assert len(spec.points) == 36 + 3
    static = [p for p in spec.points if p.case.drive.kind == "static"]
    assert [p.case.forces.hamaker for p in static] == [1e-20, 5e-20, 1e-19]
    assert len({p.key for p in spec.points}) == len(spec.points)
    assert spec.override_keys == ["forces.hamaker", "drive.speed", "drive.kind"]


def test_grid_product_order_then_cases_and_common_set():
    spec = parse_sweep(tomllib.loads("""
        [set]
        numerics.dr = 7e-9
        [grid]
        forces.hamaker = [1e-20, 1e-19]
        "drive.speed" = [1e-6, 2e-6, 5e-6]
        [[cases]]
        drive = {kind = "static"}
    """))
    assert len(spec.points) == 7
    assert [p.index for p in spec.points] == list(range(7))
    first = spec.points[:3]
    assert [p.overrides["drive.speed"] for p in first] == [1e-6, 2e-6, 5e-6]  # last key fastest
    assert all(p.overrides["forces.hamaker"] == 1e-20 for p in first)
    assert spec.points[-1].overrides == {"drive.kind": "static"}
    assert all(p.case.numerics.dr == 7e-9 for p in spec.points)
    assert "numerics.dr" not in spec.override_keys  # [set] is not a column


def test_no_grid_no_cases_is_the_base_case():
    spec = parse_sweep({})
    assert len(spec.points) == 1 and spec.points[0].case == default_case()


def test_linspace_and_logspace_ranges():
    spec = parse_sweep({"grid": {"drive": {"speed": {"linspace": [1e-6, 3e-6, 3]}}}})
    assert [p.case.drive.speed for p in spec.points] == [1e-6, 2e-6, 3e-6]
    spec = parse_sweep({"grid": {"drive.speed": {"logspace": [1e-7, 1e-5, 3]}}})
    assert [p.case.drive.speed for p in spec.points] == [1e-7, 1e-6, 1e-5]


def test_base_case_path_is_relative_to_the_sweep_file(tmp_path):
    (tmp_path / "base.toml").write_text(
        "[geometry]\nradius = 5e-6\n[forces]\nhamaker = 1e-20\nz0 = 0.5e-9\n"
        "[material]\nE = 1e9\n[drive]\nkind = 'static'\nstart = 10e-9\nturn = -5e-9\n"
    )
    (tmp_path / "s.toml").write_text('base = "base.toml"\n[grid]\ngeometry.radius = [5e-6, 1e-5]\n')
    spec = load_sweep(tmp_path / "s.toml")
    assert [p.case.radius for p in spec.points] == [5e-6, 1e-5]
    assert all(p.case.material.is_elastic for p in spec.points)


def test_case_key_depends_on_case_solver_and_version(monkeypatch):
    case = default_case()
    key = case_key(case, "halfspace")
    assert key == case_key(default_case(), "halfspace")
    assert key != case_key(case, "fem")
    assert key != case_key(case.with_overrides({"drive.speed": 2e-6}), "halfspace")
    monkeypatch.setattr(spec_mod, "__version__", "999")
    assert key != case_key(case, "halfspace")


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"gird": {}}, r"sweep.gird: unknown key; did you mean 'grid'\?"),
        ({"solver": "halfspce"}, r"did you mean 'halfspace'"),
        ({"grid": {"drive.sped": [1e-6]}}, r"drive.sped: unknown key; did you mean 'speed'\?.*sweep point 0"),
        ({"grid": {"drvie.speed": [1e-6]}}, r"unknown section; did you mean 'drive'\?"),
        ({"grid": {"drive.speed": 1e-6}}, r"grid.drive.speed: must be a non-empty list"),
        ({"grid": {"drive.speed": []}}, r"non-empty list"),
        ({"grid": {"drive.speed": {"logspace": [0, 1, 3]}}}, r"logspace needs finite start, stop > 0"),
        ({"grid": {"drive.speed": {"logspace": [1e-6, 1e-5]}}}, r"\[start, stop, n\]"),
        ({"grid": {"drive.speed": [1e-6, -1e-6]}}, r"drive.speed: must be > 0.*sweep point 1"),
        ({"grid": {"drive.speed": [1e-6, 1e-6]}}, r"points 0 and 1 are the same case"),
        ({"cases": [{"material": {"E_0": 1e8}}]}, r"material.E_0: must be > material.E_inf"),
        ({"cases": {"drive.speed": 1e-6}}, r"\[\[cases\]\]"),
        ({"base": 3}, r"sweep.base: must be a path"),
        ({"base": "/nonexistent/case.toml"}, r"cannot read case file"),
    ],
)
def test_invalid_sweeps_are_case_errors(data, match):
    with pytest.raises(CaseError, match=match):
        parse_sweep(data)


def test_command_line_values_override_the_file():
    spec = parse_sweep(
        tomllib.loads(DEFAULT_SWEEP_TOML),
        solver="halfspace",
        set_overrides={"numerics.step_tol": 1e-11},
        grid_overrides={"drive.speed": [1e-6, 2e-6]},
    )
    assert len(spec.points) == 3 * 2 + 3
    assert all(p.case.numerics.step_tol == 1e-11 for p in spec.points)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("drive.speed=1e-6,2e-6", ("drive.speed", [1e-6, 2e-6])),
        ("drive.speed=[1e-6, 2e-6]", ("drive.speed", [1e-6, 2e-6])),
        ("drive.speed=1e-6", ("drive.speed", [1e-6])),
        ("drive.kind=triangle,static", ("drive.kind", ["triangle", "static"])),
        ("drive.speed={logspace = [1e-8, 1e-4, 5]}", ("drive.speed", {"logspace": [1e-8, 1e-4, 5]})),
    ],
)
def test_parse_grid(text, expected):
    assert parse_grid(text) == expected


def _cli(*args, cwd):
    return run_cli("sweep", *args, cwd=cwd)


def test_cli_bad_sweep_file_exit_2_without_traceback(tmp_path):
    (tmp_path / "bad.toml").write_text("[grid]\ndrive.speed = [1e-6, -2]\n")
    (tmp_path / "broken.toml").write_text("[grid\n")
    for name in ("bad.toml", "broken.toml", "missing.toml"):
        proc = _cli(name, "--out", "o", cwd=tmp_path)
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr
        assert proc.stderr.startswith("vecontact: error:")
    assert not (tmp_path / "o").exists()  # nothing written for an invalid sweep


def test_cli_dry_run_lists_the_default_points(tmp_path):
    proc = _cli("--dry-run", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("39 points, solver halfspace")
    assert len(lines) == 40 and "drive.kind=static" in lines[-1]
    assert not (tmp_path / "vecontact-out").exists()
