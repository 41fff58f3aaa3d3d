"""The travelling body wave and its analytic derivatives (MODEL.md §2).

``y(x, t) = (c1 x + c2 x^2) sin(k x + s w t)`` with ``s = wave.phase_sign`` (-1 by default),
x (m) measured backwards from the first tail joint in tail frame 0, y (m) to the fish's right.
All functions broadcast ``x`` against ``t`` with NumPy rules.

Examples
--------
>>> import numpy as np
>>> from caranx.design import BodyWave
>>> from caranx.wave import wave_y
>>> w = BodyWave(c1=0.3, c2=0.0, k=13.6, f=1.0)
>>> float(wave_y(w, 0.0, 0.3))
0.0
"""

from __future__ import annotations

from typing import Any

import numpy as np

from caranx.design import BodyWave

__all__ = [
    "posture_times",
    "wave_d2y_dt2",
    "wave_d2y_dx2",
    "wave_d2y_dxdt",
    "wave_dy_dt",
    "wave_dy_dx",
    "wave_y",
    "wave_y_and_slope",
]


def _parts(w: BodyWave, x: Any, t: Any) -> tuple[np.ndarray, ...]:
    x = np.asarray(x, dtype=float)
    t = np.asarray(t, dtype=float)
    env = (w.c1 + w.c2 * x) * x
    denv = w.c1 + 2.0 * w.c2 * x
    phase = w.k * x + w.phase_sign * w.omega * t
    return x, env, denv, np.sin(phase), np.cos(phase)


def wave_y(w: BodyWave, x: Any, t: Any) -> np.ndarray:
    """Lateral displacement y(x, t), m."""
    _, env, _, s, _ = _parts(w, x, t)
    return env * s


def wave_y_and_slope(w: BodyWave, x: Any, t: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(y, dy/dx)`` in one pass (the root finders' inner step)."""
    _, env, denv, s, c = _parts(w, x, t)
    return env * s, denv * s + env * w.k * c


def wave_dy_dx(w: BodyWave, x: Any, t: Any) -> np.ndarray:
    """Slope dy/dx (dimensionless)."""
    return wave_y_and_slope(w, x, t)[1]


def wave_d2y_dx2(w: BodyWave, x: Any, t: Any) -> np.ndarray:
    """Curvature term d2y/dx2, 1/m."""
    _, env, denv, s, c = _parts(w, x, t)
    return 2.0 * w.c2 * s + 2.0 * denv * w.k * c - env * w.k**2 * s


def wave_dy_dt(w: BodyWave, x: Any, t: Any) -> np.ndarray:
    """Lateral velocity dy/dt, m/s."""
    _, env, _, _, c = _parts(w, x, t)
    return env * w.phase_sign * w.omega * c


def wave_d2y_dt2(w: BodyWave, x: Any, t: Any) -> np.ndarray:
    """Lateral acceleration d2y/dt2, m/s^2."""
    _, env, _, s, _ = _parts(w, x, t)
    return -env * w.omega**2 * s


def wave_d2y_dxdt(w: BodyWave, x: Any, t: Any) -> np.ndarray:
    """Rate of change of the slope, d2y/dxdt, 1/s."""
    _, env, denv, s, c = _parts(w, x, t)
    return w.phase_sign * w.omega * (denv * c - env * w.k * s)


def posture_times(w: BodyWave, M: int) -> np.ndarray:
    """Times t_i = i / (M f) of the M postures of one period (Eq 3), shape (M,), s."""
    return np.arange(M) / (M * w.f)
