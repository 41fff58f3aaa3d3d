"""``caranx animate``: a free-swimming run rendered as an MP4 or GIF, with a progress bar."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from caranx.cli._common import with_design

VIEWS = ("top", "3d")


def animate(
    *,
    design: Any,
    design_label: str,
    out: Annotated[Path, typer.Option("--out", help="Video file to write: .mp4 or .gif.")],
    view: Annotated[str, typer.Option("--view", help="top (outline, forces) or 3d.")] = "top",
    duration: Annotated[float, typer.Option("--duration", help="Seconds of swimming shown.")] = 4.0,
    warmup: Annotated[
        float, typer.Option("--warmup", help="Seconds simulated before the shown part (s).")
    ] = 2.0,
    fps: Annotated[float, typer.Option("--fps", help="Frames per second of video.")] = 25.0,
    mode: Annotated[
        str, typer.Option("--mode", help="prescribed (joints follow the gait) or actuated.")
    ] = "prescribed",
    forces: Annotated[
        bool,
        typer.Option("--forces/--no-forces", help="Top view: draw the fluid force on each link."),
    ] = True,
) -> None:
    """Simulate the fish swimming freely and render it headless (top view or 3-D)."""
    from caranx import _validate as v
    from caranx.errors import ParameterError
    from caranx.swim.simulate import simulate_swim
    from caranx.viz.animate import animate_3d, animate_top, rich_progress

    v.choice("--view", view, VIEWS)
    shown = v.positive("--duration", duration, "s")
    lead = v.non_negative("--warmup", warmup, "s")
    rate = v.positive("--fps", fps, "1/s")
    suffix = out.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ParameterError(f"--out must end in .mp4 or .gif, got {str(out)!r}")
    res = simulate_swim(design, lead + shown, mode=mode)
    motion = res.window(lead).to_motion(with_forces=forces and view == "top")
    motion = motion.resampled(rate)
    write = animate_top if view == "top" else animate_3d
    target = {"mp4" if suffix == ".mp4" else "gif": out}
    with rich_progress(f"rendering {view} view") as progress:
        result = write(design.fish, motion, fps=rate, progress=progress, **target)
    print(
        f"wrote {out}: {result.n_frames} frames at {result.fps:g} fps, {result.size_px[0]} x "
        f"{result.size_px[1]} px (render {result.render_s:.1f} s, encode {result.encode_s:.1f} s)"
    )


def register(app: typer.Typer) -> None:
    """Add ``animate`` to the application."""
    app.command("animate")(with_design(animate))
