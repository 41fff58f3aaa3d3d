"""World TOML files: round trip, and every kind of broken world refused by key."""

from __future__ import annotations

import math

import pytest

from caranx.errors import ParameterError
from caranx.presets import get_preset
from caranx.world.pool import default_world, load_world, save_world

FISH = get_preset("paper").fish

BASE = """
[pool]
length_m = 3.05
width_m = 1.83
depth_m = 0.56

[start]
x_m = 0.5
y_m = 0.5
heading_deg = 0.0
"""


def _write(tmp_path, text):
    p = tmp_path / "w.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_default_world_is_the_paper_pool_and_fish_fits():
    w = default_world(fish=FISH)
    assert (w.pool.length_m, w.pool.width_m, w.pool.depth_m) == (3.05, 1.83, 0.56)
    assert {o.shape.kind for o in w.obstacles} == {"circle", "box", "polygon"}


def test_round_trip(tmp_path):
    w = default_world()
    p = save_world(w, tmp_path / "rt.toml")
    w2 = load_world(p, fish=FISH)
    assert w2 == w


def test_sensors_table_is_read(tmp_path):
    text = (
        BASE
        + """
[[sensors.ir]]
name = "front"
x_m = 0.12
y_m = 0.0
angle_deg = 0.0
beam_width_deg = 6.0
max_range_m = 0.3
"""
    )
    w = load_world(_write(tmp_path, text))
    (s,) = w.sensors.ir
    assert (s.name, s.max_range_m) == ("front", 0.3)
    assert s.beam_width_rad == pytest.approx(math.radians(6.0))


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ("\n[pool2]\nx = 1\n", "unknown key world.pool2"),
        (
            "\n[[obstacles]]\nkind = 'circle'\nx_m = 1\ny_m = 1\nradius_m = 0.1\ncolour = 1\n",
            "unknown key obstacles\\[0\\].colour",
        ),
        ("\n[[obstacles]]\nkind = 'blob'\n", "obstacles\\[0\\].kind must be one of"),
        ("\n[[obstacles]]\nkind = 'circle'\nx_m = 1\ny_m = 1\n", "missing the key radius_m"),
        (
            "\n[[obstacles]]\nname='a'\nkind = 'circle'\nx_m = 3.0\ny_m = 1\nradius_m = 0.1\n",
            "obstacles\\[0\\] \\('a'\\) must lie inside",
        ),
        (
            "\n[[obstacles]]\nname='a'\nkind = 'circle'\nx_m = 1\ny_m = 1\nradius_m = 0.2\n"
            "[[obstacles]]\nname='b'\nkind = 'box'\nx_m = 1.25\ny_m = 1\nlength_m = 0.2\n"
            "width_m = 0.2\n",
            "obstacles\\[1\\] \\('b'\\) overlaps obstacles\\[0\\] \\('a'\\)",
        ),
        (
            "\n[[obstacles]]\nname='p'\nkind = 'polygon'\npoints_m = [[1, 1], [2, 1]]\n",
            "obstacles\\[0\\] \\('p'\\).*at least 3",
        ),
        (
            "\n[[sensors.ir]]\nname='s'\nx_m=0.1\ny_m=0\nangle_deg=0\nrange_m=1\n",
            "unknown key sensors.ir\\[0\\].range_m",
        ),
        ("\n[camera]\nfps = 30\n", "unknown key camera.fps"),
    ],
)
def test_broken_worlds_name_the_key(tmp_path, extra, match):
    with pytest.raises(ParameterError, match=match):
        load_world(_write(tmp_path, BASE + extra))


def test_fish_inside_an_obstacle_is_refused(tmp_path):
    # A pillar 0.1 m ahead of the head's centre of mass: the head overlaps it.
    text = BASE + "\n[[obstacles]]\nname='pillar'\nkind='circle'\nx_m=0.6\ny_m=0.5\nradius_m=0.05\n"
    p = _write(tmp_path, text)
    load_world(p)  # fine without a fish
    with pytest.raises(ParameterError, match=r"start: .*obstacles\[0\] \('pillar'\)"):
        load_world(p, fish=FISH)


def test_fish_through_a_wall_is_refused(tmp_path):
    text = BASE.replace("x_m = 0.5", "x_m = 0.2")  # the tail (0.36 m behind) is outside
    with pytest.raises(ParameterError, match=r"start: .*a wall"):
        load_world(_write(tmp_path, text), fish=FISH)


def test_syntax_error_names_the_file_and_line(tmp_path):
    with pytest.raises(ParameterError, match=r"w.toml: not valid TOML: .*line 3"):
        load_world(_write(tmp_path, "[pool]\nlength_m = 3\nwidth_m = = 2\n"))
