"""The command line on case problems: exit status 2, one clear line, no traceback."""

from __future__ import annotations

import json
import tomllib

import pytest
from cli_helpers import run_cli

from vecontact.case import DEFAULT_CASE_TOML, Case, default_case
from vecontact.cli import main, parse_assignment
from vecontact.errors import CaseError


def vecontact(*args, cwd):
    return run_cli(*args, cwd=cwd)


def assert_case_error(proc, *fragments):
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("vecontact: error:")
    for fragment in fragments:
        assert fragment in lines[0]
    assert proc.stdout == ""


def case_file(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# -- through a subprocess, as a user runs it -------------------------------------------------
def test_case_prints_the_default_toml_which_loads_into_the_same_case(tmp_path):
    proc = vecontact("case", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stderr == ""
    assert proc.stdout == DEFAULT_CASE_TOML
    assert Case.from_dict(tomllib.loads(proc.stdout)) == default_case()
    assert list(tmp_path.iterdir()) == []  # printing a case writes nothing


def test_case_with_a_file_and_overrides_prints_the_resolved_case(tmp_path):
    path = case_file(tmp_path, DEFAULT_CASE_TOML)
    proc = vecontact("case", path, "--set", "material.E=2e9", "--speed", "3e-6", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    resolved = Case.from_dict(json.loads(proc.stdout))
    assert resolved == default_case().with_overrides({"material.E": 2e9, "drive.speed": 3e-6})


@pytest.mark.parametrize(
    ("old", "new", "fragments"),
    [
        ("hamaker = 1e-19", "hamacker = 1e-19", ["forces.hamacker", "did you mean 'hamaker'"]),
        ("E_0 = 1e10", "E_0 = 1e8", ["material.E_0", "must be > material.E_inf"]),
        ("radius = 10e-6", "radius = -10e-6", ["geometry.radius", "must be > 0"]),
        ("z0 = 0.5e-9", "z0 = nan", ["forces.z0", "NaN"]),
        ("turn = -10e-9", "turn = 20e-9", ["drive.turn", "must be below drive.start"]),
        ("[material]", "[materal]", ["materal", "did you mean 'material'"]),
        ("speed = 1e-6", "speed = 1e-6\n[fem]\npoisson = 0.5", ["fem.poisson", "[0, 0.5)"]),
        ("speed = 1e-6", "speed = 1e-6 x", ["case.toml is not valid TOML"]),
    ],
    ids=["unknown-key", "E0-below-Einf", "negative-radius", "nan", "turn-above-start",
         "unknown-section", "fem-poisson", "bad-toml"],
)
def test_a_bad_case_file_exits_2_with_one_line(tmp_path, old, new, fragments):
    assert old in DEFAULT_CASE_TOML
    path = case_file(tmp_path, DEFAULT_CASE_TOML.replace(old, new))
    assert_case_error(vecontact("case", path, cwd=tmp_path), *fragments)


def test_a_missing_case_file_exits_2(tmp_path):
    assert_case_error(vecontact("case", "nope.toml", cwd=tmp_path), "cannot read case file nope.toml")


@pytest.mark.parametrize("kind", ["directory", "binary"])
def test_an_unreadable_case_file_returns_2(tmp_path, kind, capsys):
    path = tmp_path / "c.toml"
    if kind == "directory":
        path.mkdir()
    else:
        path.write_bytes(b"\xff\xfe[geometry]\n")
    assert main(["case", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vecontact: error: ") and "c.toml" in err and err.count("\n") == 1


@pytest.mark.parametrize(
    ("assignment", "fragments"),
    [
        ("drive.speed=fast", ["drive.speed", "must be a finite number, got 'fast'"]),
        ("drive.speed=-1e-6", ["drive.speed", "must be > 0 m/s"]),
        ("drive.sped=1e-6", ["drive.sped", "did you mean 'speed'"]),
        ("numerics.method=newtn", ["numerics.method", "did you mean 'newton'"]),
        ("speed", ["--set", "expects section.key=value"]),
    ],
)
def test_a_bad_set_value_exits_2(tmp_path, assignment, fragments):
    assert_case_error(vecontact("case", "--set", assignment, cwd=tmp_path), *fragments)


# -- in-process, for the finer points --------------------------------------------------------
@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["case", "--set", "material.E_0=1e9"], "material.E_0"),  # E_0 = E_inf: not viscoelastic
        (["case", "--set", "geometry.radius=0"], "geometry.radius"),
        (["case", "--set", "forces.z0=inf"], "forces.z0"),
        (["case", "--set", "material.tau=0"], "material.tau"),
        (["case", "--set", "drive.kind=\"path\""], "drive.points"),
        (["case", "--set", "numerics.n_points=3"], "numerics.n_points"),
        (["case", "--set", "fem.counterface=wall"], "fem.counterface"),
        (["case", "--speed", "0"], "drive.speed"),
    ],
)
def test_main_returns_2_and_names_the_field(argv, field, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"vecontact: error: {field}: ") and err.count("\n") == 1


def test_main_prints_a_resolved_case_as_json(capsys):
    assert main(["case", "--set", "drive.kind=static"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["drive"] == {"kind": "static", "start": 10e-9, "turn": -10e-9}


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("drive.speed=2e-6", ("drive.speed", 2e-6)),
        ("drive.speed = 2e-6", ("drive.speed", 2e-6)),
        ("drive.speed=.5e-6", ("drive.speed", 0.5e-6)),
        ("numerics.n_points=300", ("numerics.n_points", 300)),
        ("numerics.method=picard", ("numerics.method", "picard")),
        ('numerics.method="cda"', ("numerics.method", "cda")),
        ("numerics.trace_unstable=true", ("numerics.trace_unstable", True)),
        ("geometry.radius_2=inf", ("geometry.radius_2", float("inf"))),
        ("drive.points=[[0, 1e-8], [1e-3, 0.0]]", ("drive.points", [[0, 1e-8], [1e-3, 0.0]])),
        ("material.terms=[{E = 2e9, tau = 1e-4}]", ("material.terms", [{"E": 2e9, "tau": 1e-4}])),
    ],
)
def test_parse_assignment(text, expected):
    assert parse_assignment(text) == expected


@pytest.mark.parametrize("text", ["drive.speed", "=3"])
def test_parse_assignment_rejects_malformed_text(text):
    with pytest.raises(CaseError, match="expects section.key=value") as info:
        parse_assignment(text)
    assert info.value.field == "--set"


def test_a_broken_command_module_does_not_take_down_the_others(tmp_path, monkeypatch, capsys):
    (tmp_path / "broken_command_module.py").write_text("raise ImportError('missing optional dep')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr("vecontact.cli.COMMAND_MODULES", ("broken_command_module",))
    assert main(["case"]) == 0
    assert capsys.readouterr().out == DEFAULT_CASE_TOML
    with pytest.raises(SystemExit) as info:
        main(["run"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'run'" in err
    assert "could not load broken_command_module (ImportError: missing optional dep)" in err
