"""Body geometry: the profile of the design, and world positions under rigid motions."""

from __future__ import annotations

import numpy as np
import pytest

from caranx.body import body_points_world, body_profile, outline_world
from caranx.errors import ParameterError
from caranx.presets import get_preset


def test_profile_follows_the_design(paper):
    fish = paper.fish
    prof = body_profile(fish)
    assert np.isclose(prof.body_length_m, fish.body_length_m)
    assert prof.depth_at(0.0) == 0.0 and prof.width_at(0.0) == 0.0
    assert np.isclose(prof.depth_at(fish.body_length_m), fish.caudal_fin.span_m)
    L = fish.head.length_m
    assert np.isclose(prof.depth_at(L + 1e-12), fish.links[0].depth_m)
    mid = L + 1.5 * fish.links[0].length_m
    assert np.isclose(prof.depth_at(mid), 0.5 * (fish.links[1].depth_m + fish.links[1].depth_aft))
    assert np.isclose(prof.segments[0].depth_m.max(), fish.head.depth_m)
    fin_root = fish.body_length_m - fish.caudal_fin.chord_m
    assert np.isclose(prof.depth_at(fin_root), fish.links[-1].depth_aft)
    with pytest.raises(ParameterError, match="must lie on the body"):
        prof.depth_at(1.0)


@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_points_move_rigidly_with_the_head(n):
    name = "paper-7" if n == 7 else "paper"
    fish = (
        get_preset(name).fish
        if n in (4, 7)
        else get_preset("paper").fish.with_links([0.25 / n] * n)
    )
    rng = np.random.default_rng(n)
    q = rng.uniform(-0.5, 0.5, n)
    p0 = body_points_world(fish, np.zeros(3), q)
    pose = np.array([0.7, -0.3, 1.1])
    p1 = body_points_world(fish, pose, q)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    assert np.allclose(p1, p0 @ np.array([[c, s], [-s, c]]) + pose[:2])
    seg = np.linalg.norm(np.diff(p0, axis=0), axis=1)
    assert np.allclose(seg, np.concatenate([[fish.head.length_m], fish.link_lengths]))


def test_positive_joint_angle_bends_right(paper):
    pts = body_points_world(paper.fish, np.zeros(3), np.array([0.3, 0, 0, 0]))
    # heading +x: the fish's right is -y
    assert pts[-1, 1] < 0 and pts[1, 1] == 0


def test_outline_encloses_the_backbone(paper):
    from matplotlib.path import Path

    q = np.radians([10, 15, -20, -30])
    poly = outline_world(paper.fish, np.array([0.2, 0.1, 0.4]), q)
    pts = body_points_world(paper.fish, np.array([0.2, 0.1, 0.4]), q)
    inner = pts[1:-1]  # joints (the nose and tip are on the boundary)
    assert Path(poly).contains_points(inner).all()
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))
    assert 0.01 < area < paper.fish.body_length_m * paper.fish.head.width_m
