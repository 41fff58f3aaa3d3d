"""``caranx reproduce``: the gait steps' files, failure handling, and the summary."""

from __future__ import annotations

import numpy as np
import pytest

from caranx.errors import ParameterError
from caranx.report import reproduce as rep


def test_gait_steps_write_the_paper_artefacts(run_cli, tmp_path):
    code, _out, err = run_cli(
        "reproduce",
        "--out",
        str(tmp_path),
        "--quick",
        "--only",
        "design,fig3,table1,table2,firmware",
    )
    assert code == 0, err
    for f in (
        "summary.md",
        "design.toml",
        "figures/fig03_waves.png",
        "tables/table1_dh.csv",
        "tables/table1_dh.md",
        "tables/table2_joint_angles.csv",
        "tables/table2_joint_angles.md",
        "firmware/caranx_gait.h",
        "firmware/caranx_gait/caranx_gait.ino",
        "firmware/caranx_gait.py",
    ):
        assert (tmp_path / f).stat().st_size > 0, f
    summary = (tmp_path / "summary.md").read_text()
    assert (
        "Assumptions and their sources" in summary
        and "`fish.links[*].length_m` | assumed" in summary
    )
    rows = np.loadtxt(tmp_path / "tables/table2_joint_angles.csv", delimiter=",", skiprows=1)
    assert rows.shape == (18, 6)


def test_a_failed_step_is_named_and_the_others_still_run(monkeypatch, tmp_path, paper):
    def boom(ctx):
        raise RuntimeError("kaput")

    steps = [
        rep.Step("first", "ok step", lambda ctx: ctx.write_text("a.txt", "a")),
        rep.Step("broken", "a broken step", boom),
        rep.Step("last", "ok step", lambda ctx: ctx.write_text("b.txt", "b")),
    ]
    monkeypatch.setattr(rep, "all_steps", lambda: steps)
    result = rep.reproduce(paper, tmp_path)
    assert not result.ok and [o.name for o in result.failed] == ["broken"]
    assert (tmp_path / "a.txt").exists() and (tmp_path / "b.txt").exists()
    assert "kaput" in (tmp_path / "errors.log").read_text()
    assert "FAILED: RuntimeError: kaput" in (tmp_path / "summary.md").read_text()


def test_cli_exits_1_naming_the_failed_step(monkeypatch, run_cli, tmp_path):
    def boom(ctx):
        raise RuntimeError("kaput")

    monkeypatch.setattr(rep, "all_steps", lambda: [rep.Step("broken", "broken", boom)])
    code, _, err = run_cli("reproduce", "--out", str(tmp_path))
    last = err.splitlines()[-1]
    assert code == 1 and last.startswith("caranx: error: reproduce: step(s) failed: broken")


def test_unknown_step_is_refused(paper, tmp_path):
    with pytest.raises(ParameterError, match="unknown step"):
        rep.reproduce(paper, tmp_path, only=["nope"])
