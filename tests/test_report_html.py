"""index.html: built from the sections, self-contained, every file linked; and Fig 13."""

from __future__ import annotations

import csv
import html.parser
from pathlib import Path

import numpy as np
import pytest

from caranx.errors import ParameterError
from caranx.presets import get_preset
from caranx.report.html import build_index_html, csv_to_html, render_markdown
from caranx.report.reproduce import Section, StepOutcome, reproduce
from caranx.table import joint_table


class _Tags(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.stack: list[str] = []
        self.parents: list[tuple[str, tuple[str, ...]]] = []

    def handle_starttag(self, tag, attrs):  # type: ignore[no-untyped-def]
        self.tags.append((tag, dict(attrs)))
        self.parents.append((tag, tuple(self.stack)))
        if tag not in {"img", "source", "meta", "link", "br"}:
            self.stack.append(tag)

    def handle_endtag(self, tag):  # type: ignore[no-untyped-def]
        if tag in self.stack:
            while self.stack.pop() != tag:
                pass


def _parse(page: str) -> _Tags:
    p = _Tags()
    p.feed(page)
    return p


def test_markdown_tables_lists_and_escaping() -> None:
    out = render_markdown("| a | b |\n|---|---|\n| `x` | <b>y</b> |\n\n- [f](f.csv)\n")
    assert "<table>" in out and "<td><code>x</code></td>" in out
    assert "&lt;b&gt;y&lt;/b&gt;" in out  # raw HTML is shown, not obeyed
    assert '<li><a href="f.csv">f</a></li>' in out


def test_csv_preview(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "name"])
        for i in range(30):
            w.writerow([f"{0.1 * i:.1f}", f"<row {i}>"])
    out = csv_to_html(path, max_rows=10)
    tags = _parse(out)
    assert [t for t, _ in tags.tags].count("tr") == 11  # header + 10 rows
    assert '<td class="num">0.9</td>' in out and "&lt;row 9&gt;" in out
    assert "row 10" not in out and "First 10 of 30 rows." in out


def _fake_report(tmp_path: Path) -> tuple[str, list[str]]:
    files = [
        "figures/a.png",
        "anim/a.mp4",
        "anim/a.gif",
        "anim/b.gif",
        "data/run.csv",
        "tables/t.md",
        "body/fish.glb",
    ]
    for rel in files:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_bytes(b"x")
    (tmp_path / "data/run.csv").write_text("a,b\n1,2\n")
    (tmp_path / "tables/t.md").write_text("| q | deg |\n|---|---|\n| 1 | 16.7 |\n")
    sections = [
        Section("s1", "First <section>", "Some *text* & more.", files[:4]),
        Section("s2", "Second", "Tables.", files[4:]),
    ]
    outcomes = [StepOutcome("s1", "one", True, 0.5), StepOutcome("s2", "two", False, 0.1, "Boom")]
    page = build_index_html(
        tmp_path,
        title="T",
        description="D",
        outcomes=outcomes,
        sections=sections,
        assumptions_markdown="| parameter | source |\n|---|---|\n| `x` | paper |",
        files=[*files, "summary.md"],
    )
    return page, files


def test_page_shows_every_file_and_needs_no_network(tmp_path: Path) -> None:
    page, files = _fake_report(tmp_path)
    p = _parse(page)
    imgs = [a["src"] for t, a in p.tags if t == "img"]
    sources = [(a["src"], a["type"]) for t, a in p.tags if t == "source"]
    links = {a["href"] for t, a in p.tags if t == "a"}
    assert sources == [("anim/a.mp4", "video/mp4")]
    # the GIF of the video is its fallback inside <video>, not shown twice; b.gif stands alone
    assert imgs.count("anim/a.gif") == 1 and "anim/b.gif" in imgs and "figures/a.png" in imgs
    parents = dict(
        (a.get("src"), par)
        for (t, a), (_, par) in zip(p.tags, p.parents, strict=True)
        if t == "img"
    )
    assert "video" in parents["anim/a.gif"] and "video" not in parents["anim/b.gif"]
    assert set(files) | {"summary.md"} <= links  # every file is linked
    # tables from CSV and Markdown are rendered
    assert '<td class="num">2</td>' in page and "<td>16.7</td>" in page
    # order of sections, escaping, status and assumptions
    assert page.index("First &lt;section&gt;") < page.index("Second")
    assert "<em>text</em> &amp; more." in page
    assert "FAILED" in page and "Boom" in page and "errors.log" in page
    assert "Assumptions and their sources" in page and "<td>paper</td>" in page
    # self-contained: nothing is fetched from elsewhere, no script
    for tag, attrs in p.tags:
        for key in ("src", "href"):
            val = attrs.get(key) or ""
            assert "//" not in val, (tag, val)
    assert not any(t == "script" for t, _ in p.tags)


def test_reproduce_writes_index_next_to_summary(tmp_path: Path) -> None:
    result = reproduce(get_preset("paper"), tmp_path, quick=True, only=["fig13"])
    assert result.ok
    index = tmp_path / "index.html"
    assert index.is_file() and (tmp_path / "summary.md").is_file()
    assert "index.html" in result.files
    page = index.read_text()
    assert 'src="figures/fig13_visual_simulation.png"' in page
    assert "Fig 13: visual simulation sequence" in page


def test_fig13_has_one_panel_per_pose() -> None:
    from caranx.viz.fig13 import plot_fig13

    design = get_preset("paper")
    table = joint_table(design)
    fig = plot_fig13(design.fish, table, n_poses=4)
    try:
        assert len(fig.axes) == 4
        titles = [ax.get_title() for ax in fig.axes]
        assert titles[2].startswith(f"t = {0.5 * table.period_s:.3f} s")
        with pytest.raises(ParameterError, match="head_pose"):
            plot_fig13(design.fish, table, n_poses=4, head_pose=np.zeros((3, 3)))
    finally:
        import matplotlib.pyplot as plt

        plt.close("all")


def test_shading_lights_faces_that_face_the_light() -> None:
    """Outward normals: the top of the straight body is lit, its underside only ambient."""
    from caranx.viz.body3d import body_mesh
    from caranx.viz.fig13 import LIGHT_DIRECTION, shade_faces, view_direction

    mesh = body_mesh(get_preset("paper").fish)
    vert = mesh.vertices()
    colors = shade_faces(mesh, vert, ambient=0.3)
    base = mesh.face_colors()
    tri = vert[mesh.faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    top = np.argmax(n[:, 2])  # the face looking most nearly straight up
    bottom = np.argmin(n[:, 2])
    ratio_top = colors[top, 0] / base[top, 0]
    assert ratio_top == pytest.approx(0.3 + 0.7 * max(float(n[top] @ LIGHT_DIRECTION), 0.0))
    assert ratio_top > 0.8
    assert colors[bottom, 0] / base[bottom, 0] == pytest.approx(0.3)
    # seen from straight above, the underside is culled and the top is opaque
    culled = shade_faces(mesh, vert, view=view_direction(90.0, 0.0))
    assert culled[bottom, 3] == 0.0 and culled[top, 3] == 1.0
    assert np.all(culled[n[:, 2] < -1e-9, 3] == 0.0)  # every face looking down is culled
    assert np.all(culled[n[:, 2] > 1e-9, 3] == 1.0)  # every face looking up is kept


def test_time_series_csv_is_linked_not_inlined(tmp_path: Path) -> None:
    from caranx.report.html import CSV_INLINE_MAX_ROWS, file_html

    small = tmp_path / "small.csv"
    small.write_text("f,speed\n" + "".join(f"{i},{i * 0.1}\n" for i in range(5)))
    long = tmp_path / "long.csv"
    long.write_text("t,x\n" + "".join(f"{i},{i}\n" for i in range(CSV_INLINE_MAX_ROWS + 1)))
    wide = tmp_path / "wide.csv"
    wide.write_text(",".join(f"c{i}" for i in range(20)) + "\n" + ",".join("1" * 20) + "\n")
    assert "<table>" in file_html(tmp_path, "small.csv", ["small.csv"])
    assert file_html(tmp_path, "long.csv", ["long.csv"]) == ""
    assert file_html(tmp_path, "wide.csv", ["wide.csv"]) == ""
