"""Benchmark the pool simulation (issue 5). Run by hand:

    python benchmarks/bench_pool.py

Prints the wall-clock time of one simulated minute in the default pool (autonomous mode, the
paper's fish, prescribed joints, dt = 1 ms, contact every 10 ms, control at 25 Hz), best and
median of 3 after a warm-up run that compiles the swimmer's kernel, and the collisions,
distance and detections of a 120 s autonomous run and of the shipped remote demo (20 s, its
planned length, and 120 s). ``--seeds N`` instead runs the 120 s autonomous run for seeds
0..N-1 only and prints a per-seed table (collisions, distance, detections).
"""

from __future__ import annotations

import platform
import statistics
import sys
import time
from importlib import resources

import numpy as np

from caranx import get_preset
from caranx.world.behaviours import Autonomous, RemoteControl, load_commands
from caranx.world.pool import default_world
from caranx.world.sim import simulate_pool


def seeds(n: int) -> None:
    """The 120 s autonomous run for seeds 0..n-1: one line per seed, then a Markdown table."""
    design = get_preset("paper")
    world = default_world(fish=design.fish)
    rows = []
    for seed in range(n):
        r = simulate_pool(design, world, Autonomous(), duration_s=120.0, seed=seed)
        where = [
            (round(e.t, 2), e.details["surface"], e.details["part"])
            for e in r.events
            if e.kind == "collision"
        ]
        legs = [
            float(
                np.linalg.norm(
                    np.diff(r.pose[(r.t >= t0) & (r.t <= t0 + 20.0), :2], axis=0), axis=1
                ).sum()
            )
            for t0 in np.arange(0.0, 100.0 + 1e-9, 20.0)
        ]
        rows.append(
            (seed, r.collisions, r.distance_m, r.detections, min(legs), float(r.clearance_m.min()))
        )
        print(
            f"autonomous 120 s, seed {seed}: collisions {r.collisions} {where}, distance "
            f"{r.distance_m:.2f} m, detections {r.detections}, least distance in a 20 s "
            f"window {min(legs):.2f} m, smallest clearance {r.clearance_m.min():.3f} m",
            flush=True,
        )
    print()
    print(
        "| seed | collisions | distance (m) | detections | least m per 20 s "
        "| smallest clearance (m) |"
    )
    print("|---|---|---|---|---|---|")
    for seed, c, d, det, leg, clr in rows:
        print(f"| {seed} | {c} | {d:.2f} | {det} | {leg:.2f} | {clr:.3f} |")
    print(f"total collisions over {n} seeds: {sum(row[1] for row in rows)}")


def main() -> None:
    if "--seeds" in sys.argv:
        seeds(int(sys.argv[sys.argv.index("--seeds") + 1]))
        return
    design = get_preset("paper")
    world = default_world(fish=design.fish)
    simulate_pool(design, world, Autonomous(), duration_s=1.0, seed=0)  # compile
    times = []
    for seed in range(3):
        t0 = time.perf_counter()
        simulate_pool(design, world, Autonomous(), duration_s=60.0, seed=seed)
        times.append(time.perf_counter() - t0)
    print(f"python {platform.python_version()} on {platform.machine()}")
    print(
        f"one simulated minute: best {min(times):.2f} s, median {statistics.median(times):.2f} s"
        f" of {len(times)}"
    )
    auto = simulate_pool(design, world, Autonomous(), duration_s=120.0, seed=0)
    print(
        f"autonomous 120 s, seed 0: collisions {auto.collisions}, distance "
        f"{auto.distance_m:.2f} m, detections {auto.detections}, smallest clearance "
        f"{auto.clearance_m.min():.3f} m"
    )
    demo = resources.files("caranx.world").joinpath("data", "remote_demo.txt")
    for duration in (20.0, 120.0):
        remote = simulate_pool(
            design, world, RemoteControl(load_commands(str(demo))), duration_s=duration, seed=0
        )
        print(
            f"remote demo {duration:g} s, seed 0: collisions {remote.collisions}, distance "
            f"{remote.distance_m:.2f} m, detections {remote.detections}, held turns "
            f"{remote.count('turn_held')}, released {remote.count('turn_released')}"
        )


if __name__ == "__main__":
    main()
