"""D-H kinematics: conventions agree, frames match the planar closed form, batching works."""

from __future__ import annotations

import numpy as np
import pytest

from caranx.errors import ParameterError
from caranx.kinematics import dh_table, dh_transform, joint_points, tail_tip_pose
from caranx.table import joint_table


@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_standard_and_modified_conventions_agree(n):
    rng = np.random.default_rng(n)
    lengths = rng.uniform(0.02, 0.1, n)
    q = rng.uniform(-1, 1, (25, n))
    std = dh_table(lengths, convention="standard").tip(q)
    mod = dh_table(lengths, convention="modified").tip(q)
    assert std.shape == (25, 4, 4)
    assert np.max(np.abs(std - mod)) < 1e-14


@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_frames_match_planar_closed_form(n):
    rng = np.random.default_rng(10 + n)
    lengths = rng.uniform(0.02, 0.1, n)
    q = rng.uniform(-1, 1, (8, n))
    frames = dh_table(lengths).forward(q)
    pts = joint_points(lengths, q)
    assert np.allclose(frames[..., :2, 3], pts, atol=1e-15)
    pose = tail_tip_pose(lengths, q)
    phi = np.arctan2(frames[:, -1, 1, 0], frames[:, -1, 0, 0])
    assert np.allclose(pose[:, :2], pts[:, -1]) and np.allclose(pose[:, 2], q.sum(1))
    assert np.allclose(np.angle(np.exp(1j * (phi - pose[:, 2]))), 0, atol=1e-12)
    # rotations stay orthonormal
    R = frames[..., :3, :3]
    assert np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-12)


def test_general_dh_transform_against_composition():
    # Rz(theta) Tz(d) Tx(a) Rx(alpha) for a non-planar row (tests the general formula).
    th, d, a, al = 0.3, 0.02, 0.05, 0.4

    def rz(t):
        return np.array(
            [
                [np.cos(t), -np.sin(t), 0, 0],
                [np.sin(t), np.cos(t), 0, 0],
                [0, 0, 1, 0],
                [0, 0, 0, 1],
            ]
        )

    def rx(t):
        return np.array(
            [
                [1, 0, 0, 0],
                [0, np.cos(t), -np.sin(t), 0],
                [0, np.sin(t), np.cos(t), 0],
                [0, 0, 0, 1],
            ]
        )

    def tr(x, z):
        m = np.eye(4)
        m[0, 3], m[2, 3] = x, z
        return m

    std = rz(th) @ tr(0, d) @ tr(a, 0) @ rx(al)
    mod = rx(al) @ tr(a, 0) @ rz(th) @ tr(0, d)
    assert np.allclose(dh_transform(th, d, a, al, convention="standard"), std)
    assert np.allclose(dh_transform(th, d, a, al, convention="modified"), mod)


def test_fk_of_the_paper_table_hits_the_wave(paper):
    table = joint_table(paper)
    tips = dh_table(table.link_lengths_m).tip(table.angles_rad)
    assert np.allclose(tips[:, :2, 3], table.joint_points_m[:, -1], atol=1e-12)


def test_markdown_has_a_row_per_link(paper):
    md = dh_table(paper.fish.link_lengths).to_markdown()
    assert md.count("\n| ") == 4 and "0.0625" in md
    assert "tool" in dh_table(paper.fish.link_lengths, convention="modified").to_markdown()


def test_bad_input():
    with pytest.raises(ParameterError, match="link_lengths"):
        dh_table([0.1, -0.1])
    with pytest.raises(ParameterError, match="convention"):
        dh_table([0.1], convention="craig")
    with pytest.raises(ParameterError, match="2 joint angles"):
        dh_table([0.1, 0.1]).tip(np.zeros(3))
