"""``vecontact run``: outputs, exit codes, messages (the README's main command as a process)."""

import csv
import json
import math
import subprocess
import sys

import pytest
from cli_helpers import run_cli as vecontact


def vecontact_process(*args):
    return subprocess.run([sys.executable, "-m", "vecontact", *args], capture_output=True,
                          text=True, timeout=300)


def test_default_run_writes_complete_outputs(tmp_path):
    """The README's main command: the embedded case 3 loop at 1 um/s."""
    proc = vecontact_process("run", "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "out"
    for name in ("summary.json", "trajectory.csv", "profiles.npz", "force.png"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["solver"] == "halfspace" and summary["method"] == "newton"
    assert summary["case"]["drive"] == {"kind": "triangle", "start": 1e-8, "turn": -1e-8,
                                        "speed": 1e-6}
    # pull-off: positive tension above the JKR value (viscoelastic enhancement)
    assert summary["pull_off_over_jkr"] > 1.0
    assert summary["pull_off_force_N"] == pytest.approx(
        summary["pull_off_over_jkr"] * 1.5 * math.pi * 1e-5 * 1e-19 / (16 * math.pi * 0.25e-18))
    assert summary["dissipated_energy_J"] > 0
    assert [j["kind"] for j in summary["jumps"]][-1] == "out"
    with open(out / "trajectory.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["branch"] for r in rows} == {"approach", "retract"}
    assert all(math.isfinite(float(r["force_N"])) for r in rows)
    assert "pull-off / JKR" in proc.stdout


@pytest.mark.parametrize("method", ["picard", "cda"])
def test_other_methods_run(tmp_path, method):
    # precontact loop (10 -> 3 nm): Picard at its published 0.01 nm steps stays cheap
    proc = vecontact("run", "--quiet", "--no-plots", "--method", method, "--out", str(tmp_path),
                     "--set", "drive.turn=3e-9", "--speed", "5e-6")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "summary.json").read_text())["method"] == method
    assert proc.stdout == ""  # --quiet


@pytest.mark.parametrize(
    "args, field",
    [
        (["--speed=-1e-6"], "drive.speed"),
        (["--set", "material.E_0=5e8"], "material.E_0"),
        (["--set", "numerics.dr=1e-6"], "numerics.dr"),
        (["--set", "numerics.metod=picard"], "numerics.metod"),
        (["--set", "drive.turn=20e-9"], "drive.turn"),
    ],
)
def test_bad_input_exit_2(tmp_path, args, field):
    proc = vecontact("run", "--quiet", "--out", str(tmp_path / "out"), *args)
    assert proc.returncode == 2
    assert field in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_solver_failure_exit_1_says_where(tmp_path):
    proc = vecontact("run", "--quiet", "--out", str(tmp_path / "out"),
                     "--set", "numerics.max_iterations=1")
    assert proc.returncode == 1
    assert "solver failed" in proc.stderr and "h0 =" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()  # complete or absent
