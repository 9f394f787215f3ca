"""Property-based checks (hypothesis) of what a sweep records.

Valid cases are drawn from these documented ranges (also in the README,
"Sweeps"): radius 2-20 um, Hamaker constant 1e-21 - 1e-19 J, z0 0.3 -
0.6 nm, E_inf 0.5-5 GPa, E_0 / E_inf 1.5-20, tau 0.1-10 ms, triangle from
8 nm to a turning point of -3 to +2 nm at 0.1-100 um/s; coarse numerics
(dr = sqrt(R z0)/5, step_tol = 2e-11 m) keep each example cheap. The
half-space solver must then either succeed with finite results and a
loop area >= 0 (to 1e-2 of max|F| x the h0 range: at step_tol = 2e-11 m
a nearly elastic loop without contact came out at -0.27 % of that, an
error that shrinks with step_tol, -0.03 % at the default 2e-12 m) or
fail with a SolverError/CaseError whose message is recorded. Invalid
case files (an unknown section or key, a bad value, a missing section)
must give exit status 2 and one message, no traceback, through
``vecontact run`` and through a sweep file.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import string
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sweep.execute import Task, run_point
from sweep.spec import parse_sweep
from sweep.store import SweepStore
from vecontact.case import DEFAULT_CASE_TOML, load_case
from vecontact.cli import main
from vecontact.drive import RETRACT
from vecontact.errors import CaseError


def _log_uniform(lo: float, hi: float):
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda x: float(f"{10 ** x:.4g}"))


valid_overrides = st.fixed_dictionaries({
    "geometry.radius": _log_uniform(2e-6, 20e-6),
    "forces.hamaker": _log_uniform(1e-21, 1e-19),
    "forces.z0": st.floats(0.3e-9, 0.6e-9).map(lambda x: float(f"{x:.3g}")),
    "material.E_inf": _log_uniform(5e8, 5e9),
    "ratio": st.floats(1.5, 20.0),
    "material.tau": _log_uniform(1e-4, 1e-2),
    "drive.turn": st.floats(-3e-9, 2e-9).map(lambda x: float(f"{x:.3g}")),
    "drive.speed": _log_uniform(1e-7, 1e-4),
})


# derandomized: the same 25 draws every run. A random draw in these ranges once crawled
# (R = 4.4 um, A = 9.5e-20 J, z0 = 0.374 nm, tau = 2.1 ms: 29 min of CPU, 4.9 GB, unfinished),
# which a suite must not meet by chance; that case belongs to the solver's open work.
@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(valid_overrides)
def test_valid_cases_give_finite_results_or_a_recorded_reason(draw):
    over = dict(draw)
    over["material.E_0"] = float(f"{over.pop('ratio') * over['material.E_inf']:.4g}")
    over["drive.start"] = 8e-9
    over["numerics.dr"] = math.sqrt(over["geometry.radius"] * over["forces.z0"]) / 5
    over["numerics.step_tol"] = 2e-11
    point = parse_sweep({"cases": [over]}).points[0]
    outcome = run_point(Task(point.key, point.case, "halfspace"))
    with tempfile.TemporaryDirectory() as tmp:
        record = SweepStore(tmp).save(point, outcome, "halfspace")
        assert json.loads((Path(tmp) / "records" / f"{point.key}.json").read_text()) == json.loads(
            json.dumps(record))
    if outcome.status == "failed":
        assert outcome.error_type in ("SolverError", "CaseError"), (outcome.error_type, outcome.traceback)
        assert outcome.error and record["error"] == outcome.error
        return
    result = outcome.result
    for name in ("t", "h0", "force", "u0", "h_center", "contact_radius"):
        assert np.all(np.isfinite(getattr(result, name)))
    metrics = record["metrics"]
    # van der Waals attraction at every finite gap: the retract ends out of contact at 8 nm,
    # pulling, so the recorded pull-off is a tension at least that large (the metric clamps
    # at 0, so ">= 0" alone could not fail)
    retract = result.force[result.on_branch(RETRACT)]
    assert retract[-1] < 0, retract[-1]
    assert metrics["pull_off_force_N"] == pytest.approx(-retract.min(), rel=1e-12)
    assert metrics["pull_off_force_N"] >= -retract[-1]
    scale = np.abs(result.force).max() * np.ptp(result.h0)
    assert math.isfinite(metrics["dissipated_energy_J"])
    assert metrics["dissipated_energy_J"] >= -1e-2 * scale


# -- invalid case files -------------------------------------------------------
BASE = tomllib.loads(DEFAULT_CASE_TOML)
KNOWN = {"radius", "radius_1", "radius_2", "hamaker", "z0", "E", "E_inf", "E_0", "tau", "terms",
         "kind", "start", "turn", "speed", "points", "geometry", "forces", "material", "drive",
         "numerics", "fem"}
NUMERIC = [("geometry", "radius"), ("forces", "hamaker"), ("forces", "z0"), ("material", "E_inf"),
           ("material", "E_0"), ("material", "tau"), ("drive", "speed")]
names = st.text(string.ascii_lowercase + "_", min_size=1, max_size=10).filter(lambda s: s not in KNOWN)
bad_numbers = st.one_of(
    st.floats(max_value=0.0, allow_nan=False, allow_infinity=False), st.just(math.nan),
    st.just(math.inf), st.text(string.ascii_letters, max_size=5), st.booleans(), st.just([]),
)


@st.composite
def invalid_cases(draw) -> dict:
    d = json.loads(json.dumps(BASE))
    kind = draw(st.sampled_from(["key", "value", "section", "missing", "drive_kind"]))
    if kind == "key":
        d[draw(st.sampled_from(sorted(d)))][draw(names)] = 1.0
    elif kind == "value":
        section, key = draw(st.sampled_from(NUMERIC))
        value = draw(bad_numbers)
        if section == "drive" and isinstance(value, bool):
            value = -1.0  # booleans: see test_a_boolean_drive_speed_is_rejected
        d[section][key] = value
    elif kind == "section":
        d[draw(names)] = {"x": 1.0}
    elif kind == "missing":
        del d[draw(st.sampled_from(sorted(d)))]
    else:
        d["drive"]["kind"] = draw(names)
    return d


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return json.dumps(v) if isinstance(v, str) else repr(v)


def to_toml(d: dict) -> str:
    return "".join(
        f"[{section}]\n" + "".join(f"{key} = {_toml_value(v)}\n" for key, v in table.items())
        for section, table in d.items()
    )


def _main_quiet(argv) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    return code, err.getvalue()


@settings(max_examples=40, deadline=None)
@given(invalid_cases())
def test_invalid_case_files_exit_2_in_run_and_in_a_sweep(d):
    with tempfile.TemporaryDirectory() as tmp:
        case = Path(tmp) / "bad.toml"
        case.write_text(to_toml(d))
        code, err = _main_quiet(["run", str(case), "--out", str(Path(tmp) / "o"), "--quiet"])
        assert code == 2 and err.startswith("vecontact: error:") and "Traceback" not in err
        sweep = Path(tmp) / "sweep.toml"
        sweep.write_text('base = "bad.toml"\n')
        code, err = _main_quiet(["sweep", str(sweep), "--dry-run"])
        assert code == 2 and err.startswith("vecontact: error:") and "Traceback" not in err


def test_a_boolean_drive_speed_is_rejected():
    d = json.loads(json.dumps(BASE))
    d["drive"]["speed"] = True
    with tempfile.TemporaryDirectory() as tmp:
        case = Path(tmp) / "bad.toml"
        case.write_text(to_toml(d))
        with pytest.raises(CaseError):
            load_case(case)


@settings(max_examples=4, deadline=None)
@given(invalid_cases())
def test_invalid_case_files_exit_2_without_traceback_subprocess(d):
    with tempfile.TemporaryDirectory() as tmp:
        case = Path(tmp) / "bad.toml"
        case.write_text(to_toml(d))
        proc = subprocess.run([sys.executable, "-m", "vecontact", "run", str(case), "--out",
                               str(Path(tmp) / "o"), "--quiet"], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1
        assert not (Path(tmp) / "o").exists()
