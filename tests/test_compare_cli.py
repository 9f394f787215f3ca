"""`vecontact figures` and `vecontact compare` through the command line."""

from __future__ import annotations

from cli_helpers import run_cli


def vecontact(*args, cwd):
    return run_cli(*args, cwd=cwd)


def test_figures_only_one_reduced_writes_its_csv_and_png(tmp_path):
    proc = vecontact("figures", "--only", "6", "--reduced", "--quiet", "--out", tmp_path / "f",
                     cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "f" / "figure_6.png").stat().st_size > 5000
    header = (tmp_path / "f" / "figure_6.csv").read_text().splitlines()[0]
    assert header.startswith("series,kind,panel,turn_m,pull_off_N,h0_m,force_N")


def test_figures_rejects_a_figure_number_out_of_range(tmp_path):
    proc = vecontact("figures", "--only", "8", cwd=tmp_path)
    assert proc.returncode == 2 and "invalid choice" in proc.stderr


def test_compare_rejects_an_unknown_study_and_a_bad_case_value(tmp_path):
    proc = vecontact("compare", "--study", "finite", cwd=tmp_path)
    assert proc.returncode == 2 and "invalid choice" in proc.stderr
    proc = vecontact("compare", "--set", "fem.poisson=0.7", cwd=tmp_path)
    assert proc.returncode == 2 and "fem.poisson" in proc.stderr and "Traceback" not in proc.stderr


def test_compare_with_nothing_to_run_still_writes_the_report(tmp_path):
    # nothing was asked for, so no solver was needed and no run failed: that is success
    # (status 1 means "a needed solver is unavailable or a run failed", compare/cli.py;
    # the FEM is a hard dependency, so it is not missing either)
    proc = vecontact("compare", "--study", "none", "--no-case", "--out", tmp_path / "c", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "no verdicts" in proc.stdout and "not available" not in proc.stdout
    assert "Verdict thresholds" in (tmp_path / "c" / "report.md").read_text()
    assert (tmp_path / "c" / "report.html").read_text().startswith("<!DOCTYPE html>")
