"""``caranx reproduce``'s pool steps: a forward-swimming and a turning sequence (Figs 15, 16)."""

from __future__ import annotations

import numpy as np


def test_pool_sequences(run_cli, tmp_path):
    code, _out, err = run_cli("reproduce", "--out", str(tmp_path), "--quick", "--only",
                              "pool-forward,pool-turn")
    assert code == 0, err
    for f in ("pool/forward.png", "pool/forward.csv", "pool/turn.png", "pool/turn.csv"):
        assert (tmp_path / f).stat().st_size > 0, f
    fwd = np.genfromtxt(tmp_path / "pool/forward.csv", delimiter=",", names=True)
    turn = np.genfromtxt(tmp_path / "pool/turn.csv", delimiter=",", names=True)
    # Forward: moving off, mostly along +x, no steering; turn: a left turn (psi increasing)
    # of more than 90 deg once 'left' is commanded at 2 s.
    assert fwd["x_m"][-1] - fwd["x_m"][0] > 0.3 and np.all(fwd["turn"] == 0)
    assert abs(np.unwrap(fwd["psi_rad"])[-1]) < np.radians(20)
    k = turn["t_s"] >= 2.0
    assert np.all(turn["turn"][k] > 0)
    assert np.unwrap(turn["psi_rad"])[-1] - np.unwrap(turn["psi_rad"])[k][0] > np.pi / 2
    summary = (tmp_path / "summary.md").read_text()
    assert "Forward swimming in the pool (Fig 15)" in summary and "0 collisions" in summary
