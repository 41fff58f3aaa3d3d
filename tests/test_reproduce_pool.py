"""``caranx reproduce``'s pool steps: a forward-swimming and a turning sequence (Figs 15, 16)."""

from __future__ import annotations

import numpy as np


def test_pool_sequences(run_cli, tmp_path):
    code, _out, err = run_cli(
        "reproduce", "--out", str(tmp_path), "--quick", "--only", "pool-forward,pool-turn"
    )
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


def test_snapshot_panels_show_one_fish_per_time(tmp_path):
    import numpy as np

    from caranx.presets import get_preset
    from caranx.viz.pool_plots import snapshot_panels
    from caranx.world.behaviours import RemoteControl, parse_commands
    from caranx.world.pool import default_world
    from caranx.world.sim import simulate_pool

    design = get_preset("paper")
    res = simulate_pool(
        design,
        default_world(fish=design.fish),
        RemoteControl(parse_commands("0 forward\n")),
        duration_s=2.0,
        seed=0,
    )
    times = np.linspace(1.0, 2.0, 6)
    fig = snapshot_panels(res, times, ncols=4)
    used = [ax for ax in fig.axes if ax.axison]
    assert len(fig.axes) == 8 and len(used) == 6
    # every panel shares one window, and its title is the snapshot's time
    assert len({ax.get_xlim() for ax in used}) == 1
    assert [ax.get_title() for ax in used][
        -1
    ] == f"6: t = {res.t[np.searchsorted(res.t, 2.0)]:.2f} s"
