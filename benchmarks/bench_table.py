"""Benchmark the joint-table compiler (issue 2). Run by hand:

    python benchmarks/bench_table.py

Prints the warm time of the paper's 18 x 4 table, of a 1000 x 12 table (both chord fit), of
the 18 x 4 area fit, and the cold start of ``caranx table --format json`` (a new Python
process each time). Targets: 18 x 4 < 1 ms warm, 1000 x 12 < 50 ms, cold start < 1.5 s.
"""

from __future__ import annotations

import platform
import shutil
import statistics
import subprocess
import sys
import time
import timeit

import numpy as np

from caranx import compute_joint_table, get_preset, joint_table


def best_of(fn, number: int, repeat: int = 7) -> float:
    """Best mean time per call (s) over ``repeat`` runs of ``number`` calls."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def cold_start(runs: int = 7) -> list[float]:
    exe = shutil.which("caranx")
    cmd = [exe] if exe else [sys.executable, "-m", "caranx"]
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run([*cmd, "table", "--format", "json"], check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return times


def main() -> None:
    design = get_preset("paper")
    wave = design.gait.wave
    joint_table(design)
    t_small = best_of(lambda: joint_table(design), 200)
    lengths12 = np.full(12, 0.25 / 12)
    t_big = best_of(lambda: compute_joint_table(wave, lengths12, M=1000), 5)
    t_area = best_of(
        lambda: compute_joint_table(wave, design.fish.link_lengths, M=18, method="area"), 20
    )
    cold = cold_start()
    machine = f"{platform.machine()} {platform.processor() or ''}".strip()
    print(f"machine: {machine}, python {platform.python_version()}")
    print(f"18 x 4 chord table (warm):   {t_small * 1e3:8.3f} ms   (target < 1 ms)")
    print(f"1000 x 12 chord table:       {t_big * 1e3:8.3f} ms   (target < 50 ms)")
    print(f"18 x 4 area table (warm):    {t_area * 1e3:8.3f} ms")
    print(
        f"cold start 'caranx table --format json': median {statistics.median(cold):.3f} s, "
        f"max {max(cold):.3f} s over {len(cold)} runs (target < 1.5 s)"
    )


if __name__ == "__main__":
    main()
