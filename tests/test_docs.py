"""docs/python.md runs: every ```python block, in order, in one namespace.

As scikit-fem runs its examples: the page is the test's input, so a change
of the API that breaks the page fails here. The blocks run in a temporary
working directory (they write a case file, a PNG and an output folder).
"""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib.pyplot as plt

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
