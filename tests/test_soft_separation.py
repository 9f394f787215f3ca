"""Soft contacts end honestly: no pull-off where the contact holds, and a retract
that goes on until the surfaces separate (``drive.retract = "until_separated"``)."""

from __future__ import annotations

import csv
import json

import pytest
from cli_helpers import run_cli

#: case 3 with a soft standard linear solid (E_0 = 10 E_inf): its 10 nm loop
#: never lets go (the relaxed JKR contact separates at h0 = 219 nm)
SOFT = ("--set", "material.E_inf=1e6", "--set", "material.E_0=1e7")
#: static pull-off / JKR at these moduli, case 3 geometry (docs/halfspace.md, Tabor table)
RELAXED = {1e8: 1.004337, 1e7: 1.0003518, 1e6: 1.0000323}


def vecontact(*args):
    return run_cli(*args)


def _summary_and_rows(out):
    summary = json.loads((out / "summary.json").read_text())
    with open(out / "trajectory.csv") as fh:
        rows = list(csv.DictReader(fh))
    return summary, rows


def test_a_soft_loop_that_ends_in_contact_reports_no_pull_off(tmp_path):
    proc = vecontact("run", "--no-plots", "--out", str(tmp_path / "out"), *SOFT)
    assert proc.returncode == 0, proc.stderr
    s, rows = _summary_and_rows(tmp_path / "out")
    assert s["separated"] is False
    assert s["pull_off_force_N"] is None and s["pull_off_over_jkr"] is None
    assert s["contact_radius_at_pull_off_m"] is None
    assert float(rows[-1]["contact_radius_m"]) > 0
    # the least force of the retract is the force where the drive stopped
    assert s["least_force_N"] == pytest.approx(float(rows[-1]["force_N"]), rel=1e-11)  # 12 digits
    assert s["least_force_N"] < 0
    assert not any(j["kind"] == "out" for j in s["jumps"])
    (line,) = [ln for ln in proc.stdout.splitlines() if "holds at the end of the drive" in ln]
    assert "no pull-off" in line and 'drive.retract = "until_separated"' in line
    # the JKR estimate of the retract separation needs past drive.start (219 nm - 10 nm)
    assert "about 209.3 nm more retract" in line


def test_a_static_soft_path_that_ends_in_contact_is_valid(tmp_path):
    """E = 1 MPa from 10 nm: in contact at the start already (the bulge jumps in far above),
    so the curve is traced from above and the path ends in contact: exit 0, no pull-off."""
    proc = vecontact("run", "--no-plots", "--quiet", "--out", str(tmp_path / "out"),
                     "--set", "material.E=1e6", "--set", "drive.kind=static")
    assert proc.returncode == 0, proc.stderr
    s, rows = _summary_and_rows(tmp_path / "out")
    assert s["separated"] is False and s["pull_off_force_N"] is None
    assert float(rows[0]["h0_m"]) == pytest.approx(10e-9) == float(rows[-1]["h0_m"])
    assert float(rows[0]["contact_radius_m"]) > 0 and float(rows[-1]["contact_radius_m"]) > 0


def test_the_cap_reached_in_contact_is_a_solver_failure_naming_it(tmp_path):
    proc = vecontact("run", "--no-plots", "--quiet", "--out", str(tmp_path / "out"), *SOFT,
                     "--set", "drive.retract=until_separated", "--set", "drive.max_retract=10e-9",
                     "--set", "numerics.max_drive_step=2e-9")
    assert proc.returncode == 1
    (line,) = proc.stderr.strip().splitlines()
    assert "drive.max_retract" in line and "still holds after 10 nm" in line
    assert not (tmp_path / "out").exists()  # nothing written for a failed run


def test_the_fem_soft_case_retracting_until_separated_matches_the_half_space():
    """E_inf = 1e8, E_0 = 1e9, R_s = 10 um on a short loop 4 -> -0.5 nm, then on until
    separated: the FEM jumps out and its pull-off is the half space's within 3 %.

    Measured: FEM 759.75 nN (jump out at 28.48 nm, 2648 steps at the default gap_tol),
    half space 767.72 nN (28.87 nm): -1.04 %; at gap_tol = 0.1 (the run here, half the
    steps) the FEM moved by -0.1 % on the 4 -> -2 nm loop. The 10 nm loop's end-of-drive
    force differs by +2 % (the finite sphere's stiffness in a large contact); a pull-off is
    taken at a small contact, where that barely matters.
    """
    import fem
    import halfspace
    from vecontact.case import load_case
    from vecontact.observables import summary

    case = load_case(None, {"material.E_inf": 1e8, "material.E_0": 1e9, "drive.start": 4e-9,
                            "drive.turn": -0.5e-9, "drive.retract": "until_separated"})
    hs = summary(halfspace.solve(case))
    fe_result = fem.solve(case.with_overrides({"fem.gap_tol": 0.1}))
    fe = summary(fe_result)
    assert fe["separated"] and hs["separated"]
    assert [j.kind for j in fe_result.jumps][-1] == "out"
    assert fe_result.h0[-1] > case.drive.start  # it retracted past the start to separate
    assert fe["pull_off_force_N"] == pytest.approx(hs["pull_off_force_N"], rel=0.03)
    # between the relaxed (static E_inf) value, 1.0043 at Tabor mu 12.7, and E_0 / E_inf
    assert RELAXED[1e8] < hs["pull_off_over_jkr"] < 10.0


def test_a_soft_sls_loop_retracting_until_separated_jumps_out_with_an_enhanced_pull_off():
    """Case 3 at E_inf = 1e7, E_0 = 1e8 (relaxed Tabor mu 59): the 10 nm loop holds at its
    end; on until separated, the retract pulls the contact along past the start until it
    jumps out (measured: 165.3 nm, 3140 steps, 12 s), with a pull-off between the relaxed
    value (static E_inf, 1.00035 JKR) and the crack limit E_0/E_inf = 10: 2.593 JKR (at
    1 um/s the edge sees neither the relaxed nor the glassy modulus alone). The E_inf = 1e6
    loop (mu 273) separates too, at 940.07 nm with 4.687 JKR after 27,782 steps and ~5 min:
    docs/halfspace.md, too long for this suite."""
    import halfspace
    from forces import jkr_separation
    from vecontact.case import load_case
    from vecontact.observables import summary

    case = load_case(None, {"material.E_inf": 1e7, "material.E_0": 1e8,
                            "drive.retract": "until_separated"})
    result = halfspace.solve(case)
    s = summary(result)
    assert s["separated"] and result.contact_radius[-1] == 0
    (out,) = [j for j in result.jumps if j.kind == "out"]
    # the held contact lets go well past the start, and later than the relaxed JKR
    # contact would under fixed grips (47.2 nm)
    assert out.h0 > case.drive.start
    assert out.h0 > jkr_separation(case.radius, case.work_of_adhesion, 1e7)
    assert result.h0[-1] == pytest.approx(out.h0_end)
    assert RELAXED[1e7] < s["pull_off_over_jkr"] < 10.0
    assert s["pull_off_force_N"] == pytest.approx(-float(result.force.min()), rel=1e-12)


def test_a_static_soft_path_retracting_until_separated_lets_go_at_the_jkr_fold():
    """E = 1 MPa (Tabor mu 273) from 10 nm, on until separated: the retract jumps out where
    the JKR contact folds under drive control (219.3 nm) with the JKR pull-off (measured:
    219.8 nm, 1.0000323 JKR, the same as a curve traced from 600 nm)."""
    import halfspace
    from forces import jkr_separation
    from vecontact.case import load_case
    from vecontact.observables import summary

    # a cap of 290 nm past the start (the default, 2.0 um, only costs a longer trace)
    case = load_case(None, {"material.E": 1e6, "drive.kind": "static",
                            "drive.retract": "until_separated", "drive.max_retract": 290e-9})
    result = halfspace.solve(case)
    s = summary(result)
    assert s["separated"] and result.contact_radius[-1] == 0
    (out,) = [j for j in result.jumps if j.kind == "out"]
    assert out.h0 == pytest.approx(jkr_separation(case.radius, case.work_of_adhesion, 1e6),
                                   rel=0.01)
    assert result.h0[-1] == pytest.approx(out.h0_end)  # the run ends where it let go
    assert s["pull_off_over_jkr"] == pytest.approx(RELAXED[1e6], rel=1e-5)


def test_a_soft_lever_pulls_off_only_when_its_base_retracts_far_enough(tmp_path):
    """Static E = 1 GPa on a 0.1 N/m cantilever from 40 nm to -5 nm: the base travel back
    to 40 nm is k times too short to pull the sphere off (the least force, 4.2 nN, is the
    spring's pull, not a pull-off); until separated the probe jumps out at the static
    curve's force minimum, 1.039 JKR at Tabor mu 2.7 (docs/halfspace.md)."""
    lever = ("--set", "material.E=1e9", "--set", "drive.kind=static", "--set", "drive.start=40e-9",
             "--set", "drive.turn=-5e-9", "--set", "cantilever.spring_constant=0.1")
    held = vecontact("run", "--no-plots", "--out", str(tmp_path / "held"), *lever)
    assert held.returncode == 0, held.stderr
    s, _ = _summary_and_rows(tmp_path / "held")
    assert s["separated"] is False and s["pull_off_force_N"] is None
    assert -s["least_force_N"] < 0.02 * s["jkr_pull_off_N"]
    assert "more base travel" in held.stdout
    free = vecontact("run", "--no-plots", "--quiet", "--out", str(tmp_path / "free"), *lever,
                     "--set", "drive.retract=until_separated")
    assert free.returncode == 0, free.stderr
    s, rows = _summary_and_rows(tmp_path / "free")
    assert s["separated"] and float(rows[-1]["contact_radius_m"]) == 0
    # one jump in, one out: the fine steps next to the pull-off fold are no jump of their own
    assert [j["kind"] for j in s["jumps"]] == ["in", "out"]
    out = [j for j in s["jumps"] if j["kind"] == "out"]
    assert "base_m" in out[-1]
    assert out[-1]["force_after_N"] == pytest.approx(0.0, abs=1e-3 * s["jkr_pull_off_N"])
    assert s["pull_off_over_jkr"] == pytest.approx(1.03909, rel=2e-3)
