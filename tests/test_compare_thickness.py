"""The thickness study: the half-space error on a layer, against its limits and the series.

Cheap settings: the default sphere (R = 10 um) with an elastic material
and weak adhesion (A = 1e-21 J: a DMT-like contact, close to the Hertz
problem the published corrections solve) on a few layers, the half-space
solver only (about 1 s CPU per layer run). The tolerances on the
published corrections are those of tests/test_halfspace_layer.py: the
apparent modulus is a Hertz fit over the approach, i.e. a weighted mean of
the force ratio over depths up to the deepest one, so the ratio's
tolerance at the deepest chi bounds it.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

from compare.runner import RunCache, load_solver
from compare.studies import thickness, write_study
from compare.studies.thickness import reference_apparent_E
from compare.verdicts import study_verdicts
from halfspace.layer import transfer_minus_one
from vecontact.case import default_case
from vecontact.cli import main
from vecontact.errors import CaseError

WEAK_ELASTIC = {"forces.hamaker": 1e-21, "material": {"E": 1e9}}
CHIS = (0.01, 0.1, 0.25, 0.5)


def _cache(**extra) -> RunCache:
    return RunCache({"halfspace": load_solver("halfspace"), **extra})


@pytest.fixture(scope="module")
def study():
    return thickness(default_case().with_overrides(WEAK_ELASTIC), chis=CHIS, fem_chis=(),
                     cache=_cache())


def _first_order(poisson: float) -> float:
    """``c1 = -2 alpha_0 / pi`` with ``alpha_0 = int (L - 1) dx`` (the rigid shift of a thick layer)."""
    alpha = quad(lambda x: transfer_minus_one(x, "bonded", poisson), 0, 60, limit=400)[0]
    return -2.0 * alpha / math.pi


def test_rows_span_the_requested_chi_and_are_layers_of_the_case(study):
    assert not study.failures and len(study.rows) == len(CHIS)
    chi, t = study.column("chi"), study.column("thickness_m")
    # chi is measured (the deepest -u0 of the layer run), near the nominal one
    assert chi == pytest.approx(CHIS, rel=0.05)
    assert np.all(np.diff(t) < 0) and np.all(study.column("a_over_t") > chi)  # adhesion: a > sqrt(R d)


def test_thick_layer_limit_is_the_first_order_shift(study):
    """t -> inf: the errors vanish, the apparent modulus as the first-order term ``c1 chi``."""
    row = study.rows[0]
    c1 = _first_order(0.3)
    # the same Hertz fit of 1 + c1 chi(delta) on the run's own depths (next order: ~c1 chi = 1 %)
    layer = _cache().run("halfspace", default_case().with_overrides(
        {**WEAK_ELASTIC, "sample": {"thickness": row["thickness_m"], "base": "bonded",
                                    "poisson": 0.3}}))
    assert row["apparent_E"] == pytest.approx(reference_apparent_E(layer, lambda x: 1 + c1 * x),
                                              rel=3e-2)
    assert 0 < row["apparent_E"] < c1 * row["chi"]  # a mean over depths up to the deepest
    assert abs(row["max_contact_radius"]) < 5e-3 and abs(row["pull_off"]) < 1e-3


def test_bonded_layer_looks_stiffer_and_the_error_grows_with_chi(study):
    apparent = study.column("apparent_E")
    radius = study.column("max_contact_radius")
    assert np.all(apparent > 0)  # the bottom effect: the layer looks stiffer than its material
    assert np.all(np.diff(apparent) > 0)
    # at a given depth a layer's surface sinks less around the contact: its contact is wider
    # (toward the intersection sqrt(2 R d)), so the half space's is smaller
    assert np.all(radius < 0) and np.all(np.diff(np.abs(radius)) > 0)


def test_the_error_law_is_first_order_at_small_chi(study):
    fit = study.fits["apparent_E"]
    # the first-order term is linear in chi; the positive chi^2 terms steepen the fit a little
    assert fit["n_points"] == len(CHIS) and 1.0 <= fit["exponent"] < 1.2
    assert "apparent_E vs a/t" in study.fits
    assert any(n.startswith("apparent_E: |error| ~") for n in study.notes)


@pytest.mark.parametrize("i", [1, 2])
def test_bonded_layer_against_dimitriadis(study, i):
    """chi = 0.1, 0.25: within 2 % of Dimitriadis et al. in F / F_Hertz (measured 0.1 %, 0.9 %)."""
    row = study.rows[i]
    ratio = (1 + row["apparent_E"]) / (1 + row["dimitriadis_apparent_E"])
    assert ratio == pytest.approx(1.0, abs=2e-2)
    assert row["garcia_apparent_E"] is None  # their series is for nu = 1/2


def test_incompressible_layer_against_garcia():
    """nu = 1/2, chi = 0.25 and 0.5: within 1 % of Garcia and Garcia 2018 (measured -0.1, -0.5 %)."""
    s = thickness(default_case().with_overrides(WEAK_ELASTIC), chis=(0.25, 0.5), fem_chis=(),
                  poisson=0.5, cache=_cache())
    for row in s.rows:
        assert (1 + row["apparent_E"]) / (1 + row["garcia_apparent_E"]) == pytest.approx(1, abs=1e-2)
    # Dimitriadis' series falls below it from chi^2 on (its second coefficient is c1^2, not
    # 7/6 c1^2, and the higher ones are smaller too): the gap grows at least like chi^2
    gap = [r["garcia_apparent_E"] - r["dimitriadis_apparent_E"] for r in s.rows]
    assert gap[0] > 0 and gap[1] / gap[0] > 4.0


def test_fem_points_only_where_asked():
    """The FEM columns at ``fem_chis`` only (a row of its own); a FEM equal to the layer kernel
    gives zeros."""
    solve = load_solver("halfspace")

    def fem(case):  # a stand-in FEM: the layer kernel itself
        return dataclasses.replace(solve(case), solver="fem", method="stand-in")

    s = thickness(default_case().with_overrides(WEAK_ELASTIC), chis=(0.1,), fem_chis=(0.5,),
                  cache=_cache(fem=fem))
    assert len(s.rows) == 2 and s.rows[0]["chi"] < s.rows[1]["chi"]
    assert "fem_pull_off" not in s.rows[0]
    assert s.rows[1]["fem_apparent_E"] == pytest.approx(0, abs=1e-12)
    assert s.rows[1]["fem_pull_off"] == pytest.approx(0, abs=1e-12)


def test_written_table_plot_and_verdicts(study, tmp_path):
    files = write_study(study, tmp_path)
    assert [f.name for f in files] == ["thickness.csv", "thickness.json", "thickness.png"]
    rows = list(csv.reader((tmp_path / "thickness.csv").open()))
    assert "apparent_E [1]" in rows[0] and "chi [1]" in rows[0] and len(rows) == len(CHIS) + 1
    meta = json.loads((tmp_path / "thickness.json").read_text())
    assert meta["fits"]["apparent_E"]["chi_max"] == 1.0
    assert (tmp_path / "thickness.png").stat().st_size > 5000
    verdict = next(v for v in study_verdicts(study) if v.label == "max contact radius")
    # within 2 % only on the thickest layer (chi = 0.01: -0.3 %)
    assert verdict.outcome == "agrees for large t" and "for t >= " in verdict.sentence


def test_a_load_drive_is_refused():
    case = default_case().with_overrides({"drive": {"kind": "load", "points": [[0, 0], [1, 1e-7]]}})
    with pytest.raises(CaseError, match="drive.kind"):
        thickness(case, chis=(0.1,), cache=_cache())


def test_compare_command_runs_the_study(tmp_path):
    out = tmp_path / "c"
    small = ("forces.hamaker=1e-21", "geometry.radius=1e-6", "drive.start=5e-9", "drive.turn=-3e-9")
    code = main(["compare", "--study", "thickness", "--reduced", "--no-case", "--quiet", "--out",
                 str(out), *(a for s in small for a in ("--set", s))])
    assert code == 0
    assert (out / "thickness.csv").exists() and (out / "thickness.png").exists()
    assert "thickness.png" in (out / "report.md").read_text()
