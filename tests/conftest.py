"""Shared fixtures. Plots render off-screen; the CLI runs in-process."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest

from caranx.presets import get_preset


@pytest.fixture
def paper():
    """The default design."""
    return get_preset("paper")


@pytest.fixture
def run_cli(capsys):
    """Run ``caranx ARGS`` in-process; returns (exit status, stdout, stderr)."""
    from caranx.cli import main

    def run(*args: str) -> tuple[int, str, str]:
        code = main(list(args))
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run
