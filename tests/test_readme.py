"""The README's example runs and prints what the README says it prints."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_example_prints_its_documented_output():
    text = README.read_text()
    match = re.search(r"```python\n(.*?)```\n\n```text\n(.*?)```", text, re.DOTALL)
    assert match, "README has no python example followed by its output"
    code, expected = match.groups()
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True
    )
    assert run.stdout == expected


def test_readme_first_screen_holds_the_two_commands_ci_runs():
    text = README.read_text()
    ci_command = (README.parent / ".ci" / "run").read_text().strip().splitlines()[-1]
    first_screen = text[: text.index("## What is in it")]
    assert ci_command in first_screen
    assert "dualmm simulate" in first_screen
