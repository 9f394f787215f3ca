"""docs/python.md runs: every ```python block, in order, in one namespace.

As scikit-fem runs its examples: the page is the test's input, so a change
of the API that breaks the page fails here. The blocks run in a temporary
working directory (they write a case file, a PNG and an output folder).
"""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib.pyplot as plt
import pytest

PAGE = Path(__file__).resolve().parents[1] / "docs" / "python.md"
BLOCK = re.compile(r"^```python\n(.*?)^```$", re.MULTILINE | re.DOTALL)


def python_blocks(text: str) -> list[str]:
    """The bodies of the ```python fences of a Markdown page, in order."""
    return BLOCK.findall(text)


def test_the_page_has_code_to_run():
    blocks = python_blocks(PAGE.read_text())
    assert len(blocks) >= 10
    assert python_blocks("x\n```python\na = 1\n```\n```text\nb\n```\n```python\nc = 2\n```\n") == [
        "a = 1\n", "c = 2\n"]


def test_python_page_runs_in_order(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    figures_before = plt.get_fignums()
    namespace: dict = {"__name__": "docs_python_md"}
    for i, code in enumerate(python_blocks(PAGE.read_text()), start=1):
        try:
            exec(compile(code, f"{PAGE.name}, block {i}", "exec"), namespace)
        except Exception as exc:
            raise AssertionError(f"docs/python.md block {i} failed:\n{code}") from exc
    out = capsys.readouterr().out
    assert "did you mean 'hamaker'?" in out and "jump out at h0 =" in out
    assert (tmp_path / "force.png").stat().st_size > 0
    assert (tmp_path / "run-default" / "summary.json").exists()
    assert plt.get_fignums() == figures_before  # the page draws without pyplot


README = PAGE.parents[1] / "README.md"
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def test_readme_python_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (code,) = python_blocks(README.read_text())
    exec(compile(code, "README.md", "exec"), {"__name__": "readme"})
    pull_off, jumps = capsys.readouterr().out.split(" ", 1)
    # case 3 at 5 um/s: 1465.1 nN = 3.907 x JKR, within 0.1 % of a 4x refined run
    # (docs/halfspace.md), so 1e-3 is the solver's accuracy; no jump at this speed
    assert float(pull_off) == pytest.approx(1.4651e-6, rel=1e-3)
    assert jumps.strip() == "[]"


def test_every_relative_link_in_the_docs_resolves():
    pages = [README, *sorted((PAGE.parent).glob("*.md"))]
    for page in pages:
        for target in LINK.findall(page.read_text()):
            if "://" in target:
                continue
            assert (page.parent / target).exists(), f"{page.name}: broken link {target}"
