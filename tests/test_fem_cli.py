"""`vecontact fem` / `vecontact mesh` on the command line: VTK read-back, exit codes."""

from __future__ import annotations

import csv
import json
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest
from cli_helpers import run_cli

SHORT = ["--set", "geometry.radius=2e-6", "--set", "drive.start=4e-9", "--set", "drive.turn=1.5e-9",
         "--set", "fem.fine_radius=80e-9", "--set", "fem.size_slope=0.5",
         "--set", "fem.max_element_size=0.4e-6", "--quiet", "--no-plots"]


def _run(*args):
    return run_cli(*args)


@pytest.fixture(scope="module")
def fem_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("fem")
    p = _run("fem", *SHORT, "--out", str(d / "out"), "--vtk", str(d / "vtk"), "--vtk-every", "3",
             "--vtk-at", "2e-9", "--no-png")
    assert p.returncode == 0, p.stderr
    return d


def test_vtk_series_reads_back(fem_run):
    pvd = fem_run / "vtk" / "sphere.pvd"
    entries = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
    times = np.array([float(e.get("timestep")) for e in entries])
    assert len(times) >= 3 and np.all(np.diff(times) > 0)
    with open(fem_run / "out" / "trajectory.csv") as fh:
        rows = list(csv.DictReader(fh))
    traj = {float(r["t_s"]): float(r["h_center_m"]) for r in rows}
    h0s = {float(r["t_s"]): float(r["h0_m"]) for r in rows}
    assert any(abs(h - 2e-9) < 1e-18 for h in h0s.values())  # --vtk-at landed on a step
    for e, t in zip(entries, times, strict=True):
        m = meshio.read(fem_run / "vtk" / e.get("file"))
        n = m.points.shape[0]
        assert m.point_data["displacement"].shape == (n, 3)
        assert m.point_data["gap"].shape == (n,) and m.point_data["traction"].shape == (n,)
        ncell = len(m.cells[0].data)
        for key in ("stress_rr", "stress_zz", "stress_tt", "stress_rz", "von_mises", "internal_0_zz"):
            assert m.cell_data[key][0].shape == (ncell,)
        # the pole: reference (0, 0), deformed by u_z
        pole = np.argmin(np.hypot(*(m.points[:, :2] - m.point_data["displacement"][:, :2]).T))
        t_key = min(traj, key=lambda k: abs(k - t))
        assert m.point_data["gap"][pole] == pytest.approx(traj[t_key], rel=1e-9)


def _short_case():
    """The case that SHORT asks for: the default case with its ``--set`` overrides."""
    from vecontact.case import default_case

    sets = [SHORT[i + 1] for i, arg in enumerate(SHORT) if arg == "--set"]
    return default_case().with_overrides({k: float(v) for k, v in (s.split("=") for s in sets)})


def test_outputs_written(fem_run):
    from vecontact.case import Case

    summary = json.loads((fem_run / "out" / "summary.json").read_text())
    with open(fem_run / "out" / "trajectory.csv") as fh:
        rows = list(csv.DictReader(fh))
    t, h0, force = (np.array([float(r[k]) for r in rows]) for k in ("t_s", "h0_m", "force_N"))
    retract = np.array([r["branch"] == "retract" for r in rows])
    case = _short_case()
    # the summary describes this run: its case, its length, its path
    assert summary["solver"] == "fem"
    assert Case.from_dict(summary["case"]).fingerprint() == case.fingerprint()
    assert summary["n_steps"] == len(rows)
    assert t[0] == 0 and t[-1] == pytest.approx(case.drive.duration, rel=1e-12)
    assert h0[0] == h0[-1] == pytest.approx(4e-9, rel=1e-12) and h0.min() == pytest.approx(1.5e-9)
    # ... and its numbers are those of the trajectory (12 significant digits in the CSV)
    assert 0 < retract.sum() < len(rows) and not retract[0] and retract[-1]
    assert summary["pull_off_force_N"] == pytest.approx(-force[retract].min(), rel=1e-10)
    assert summary["min_force_N"] == pytest.approx(force.min(), rel=1e-10)
    assert summary["max_force_N"] == pytest.approx(force.max(), rel=1e-10)
    assert summary["dissipated_energy_J"] == pytest.approx(-np.trapezoid(force, h0), rel=1e-8)
    assert not list((fem_run / "vtk").glob(".staging-*"))


def test_mesh_command(tmp_path):
    p = _run("mesh", "--out", str(tmp_path / "m.vtu"))
    assert p.returncode == 0, p.stderr
    assert "min / max angle" in p.stdout
    m = meshio.read(tmp_path / "m.vtu")
    assert "triangle6" in m.cells_dict
    folder = _run("mesh", "--quiet", "--out", str(tmp_path / "dir"))  # --out as a folder
    assert folder.returncode == 0, folder.stderr
    assert "triangle6" in meshio.read(tmp_path / "dir" / "sphere-mesh.vtu").cells_dict
    bad = _run("mesh", "--out", str(tmp_path / "m.txt"))
    assert bad.returncode == 2 and "--out" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.parametrize("setting, field", [
    ("fem.poisson=0.5", "fem.poisson"),
    ("fem.counterface='wall'", "fem.counterface"),
    ("fem.relaxation='bulk'", "fem.relaxation"),
    ("fem.pole_element_size=5e-9", "fem.pole_element_size"),
    ("fem.sphere_radius=3e-6", "fem.sphere_radius"),
])
def test_bad_fem_settings_exit_2(setting, field, tmp_path):
    p = _run("fem", "--set", setting, "--quiet", "--no-plots", "--out", str(tmp_path / "out"))
    assert p.returncode == 2
    assert not (tmp_path / "out").exists()  # refused before any work
    assert field in p.stderr and "Traceback" not in p.stderr


def test_non_convergence_exit_1(tmp_path):
    p = _run("fem", *SHORT, "--set", "fem.max_iterations=1", "--out", str(tmp_path / "o"),
             "--vtk", str(tmp_path / "v"), "--no-png")
    assert p.returncode == 1
    assert "h0 =" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "v" / "sphere.pvd").exists()
    assert not list((tmp_path / "v").glob("*.vtu"))
