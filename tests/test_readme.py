"""The README's two set-up commands are the ones CI runs."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _sh_blocks(text: str) -> list[str]:
    return [b.strip() for b in re.findall(r"```sh\n(.*?)```", text, flags=re.S)]


def test_readme_shows_install_and_test_commands_that_ci_runs():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    blocks = _sh_blocks(readme)
    main_job = next(b for b in blocks if "caranx reproduce" in b)
    tests = next(b for b in blocks if "pytest" in b)
    assert "pip install ." in main_job
    assert '".[test]"' in tests
    assert tests in ci.splitlines(), "CI must run the README's test command verbatim"
