"""The examples of crates/python/README.md run as written (from the repository's root)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
README = ROOT / "crates" / "python" / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)\n```", README.read_text(), re.S)


def test_the_readme_has_its_examples():
    assert len(BLOCKS) == 4


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_a_readme_example_runs(index, monkeypatch):
    monkeypatch.chdir(ROOT)
    exec(compile(BLOCKS[index], f"README.md example {index + 1}", "exec"), {})
