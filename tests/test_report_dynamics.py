"""The dynamics steps of ``caranx reproduce`` (quick mode) write their files and sections."""

from __future__ import annotations

import json

import numpy as np

from caranx.presets import get_preset
from caranx.report.reproduce import reproduce


def test_dynamics_steps_quick(tmp_path) -> None:
    res = reproduce(
        get_preset("paper"),
        tmp_path,
        quick=True,
        only=["equations", "state_space", "servo_check", "tracking"],
    )
    assert res.ok, [o.error for o in res.failed]
    for rel in (
        "dynamics/equations.txt",
        "dynamics/equations.tex",
        "dynamics/state_space_rest.json",
        "dynamics/servo_check.png",
        "dynamics/fig10_reference.png",
        "dynamics/fig11_paper.png",
        "dynamics/fig12_pid_tuned.png",
        "dynamics/pid_tuning.json",
    ):
        assert (tmp_path / rel).stat().st_size > 0, rel
    ss = json.loads((tmp_path / "dynamics/state_space_rest.json").read_text())
    assert np.array(ss["A"]).shape == (8, 8)
    summary = res.summary_path.read_text()
    assert "Tracking the gait at f = 1 Hz" in summary and "| paper |" in summary
