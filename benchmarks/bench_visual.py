"""Render times and file sizes of the visual steps of ``caranx reproduce`` (full and quick).

Run from the repository root::

    PYTHONPATH=src MPLBACKEND=Agg python benchmarks/bench_visual.py [OUT_DIR]

It runs the steps ``body3d``, ``fig13`` and ``animations`` on the ``paper`` design, full and
quick, and prints each step's wall-clock time, each animation's render and encode times, and
the size of every file written. Numbers go to docs/benchmarks.md.
"""

from __future__ import annotations

import re
import sys
import tempfile
import time
from pathlib import Path

from caranx.presets import get_preset
from caranx.report.reproduce import reproduce

STEPS = ["body3d", "fig13", "animations"]


def main(out_root: Path) -> None:
    design = get_preset("paper")
    for quick in (False, True):
        label = "quick" if quick else "full"
        out = out_root / label
        t0 = time.perf_counter()
        result = reproduce(design, out, quick=quick, only=STEPS)
        total = time.perf_counter() - t0
        print(f"== {label}: {total:.2f} s in total (index.html and summary.md included)")
        for o in result.outcomes:
            status = "ok" if o.ok else "FAILED " + o.error
            print(f"  step {o.name:<11} {status:<4} {o.seconds:6.2f} s")
        summary = (out / "summary.md").read_text()
        for line in summary.splitlines():
            if re.match(r"\| (top|3d) \|", line):
                print("  animation", line)
        for rel in result.files:
            print(f"  {rel:<40} {(out / rel).stat().st_size / 1024:9.1f} KB")


if __name__ == "__main__":
    if len(sys.argv) > 1:
        root = Path(sys.argv[1])
    else:
        root = Path(tempfile.mkdtemp(prefix="caranx-bench-"))
    main(root)
