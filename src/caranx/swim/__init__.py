"""The free-swimming fish: Lighthill large-amplitude elongated-body hydrodynamics per rigid
link, added mass in the mass matrix, resistive drag (MODEL.md §7).

* :func:`simulate_swim` — one run, prescribed or actuated joints, a :class:`SwimResult`;
* :class:`SwimSimulator` — a fish stepped in chunks with run-time gait commands and external
  forces (the pool's API; see :mod:`caranx.swim.simulate`);
* :func:`simulate_batch` — many gaits in parallel;
* :mod:`caranx.swim.model` — the readable reference equations; :mod:`caranx.swim._kernel` —
  the compiled twin;
* :mod:`caranx.swim.fluid` — fluid models by name; :mod:`caranx.swim.metrics` — speed,
  Strouhal number, recoil, turning, power; :mod:`caranx.swim.studies` — sweeps.

Importing this package does not compile anything; the numba kernel is compiled (and cached)
the first time a simulation runs.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "FLUID_MODELS",
    "BatchResult",
    "SwimOptions",
    "SwimResult",
    "SwimSimulator",
    "SwimState",
    "simulate_batch",
    "simulate_swim",
    "swim_metrics",
]

_LAZY = {
    "simulate_swim": "caranx.swim.simulate",
    "simulate_batch": "caranx.swim.simulate",
    "SwimSimulator": "caranx.swim.simulate",
    "SwimOptions": "caranx.swim.simulate",
    "SwimState": "caranx.swim.simulate",
    "BatchResult": "caranx.swim.simulate",
    "SwimResult": "caranx.swim.result",
    "FLUID_MODELS": "caranx.swim.fluid",
    "swim_metrics": "caranx.swim.metrics",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'caranx.swim' has no attribute {name!r}")
