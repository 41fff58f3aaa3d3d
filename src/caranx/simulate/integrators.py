"""Integrators over the RHS contract ``f(t, x) -> xdot``.

``integrate_fixed`` is the named fixed-step stepper for controller-in-the-loop runs (classic
RK4 or semi-implicit Euler); ``integrate_adaptive`` wraps :func:`scipy.integrate.solve_ivp`
for reference runs. Both raise :class:`~caranx.errors.DivergenceError` (with the time and the
state) as soon as the state stops being finite or exceeds ``max_abs``; neither ever returns
NaN.

These are the readable, general paths. A model whose hot loop is compiled (numba) may step
itself, but must keep a test holding it equal to these.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from caranx import _validate as v
from caranx.errors import DivergenceError, SimulationError

__all__ = ["INTEGRATORS", "euler_step", "integrate_adaptive", "integrate_fixed", "rk4_step"]

Rhs = Callable[[float, np.ndarray], np.ndarray]


def rk4_step(f: Rhs, t: float, x: np.ndarray, h: float) -> np.ndarray:
    """One classic fourth-order Runge-Kutta step of size ``h`` (s)."""
    k1 = f(t, x)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2)
    k4 = f(t + h, x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def euler_step(f: Rhs, t: float, x: np.ndarray, h: float) -> np.ndarray:
    """One explicit Euler step (first order; for tests and comparisons)."""
    return x + h * f(t, x)


#: Fixed-step methods by name.
INTEGRATORS: dict[str, Callable[[Rhs, float, np.ndarray, float], np.ndarray]] = {
    "rk4": rk4_step,
    "euler": euler_step,
}


def _check(t: float, x: np.ndarray, max_abs: float) -> None:
    if not np.all(np.isfinite(x)) or np.max(np.abs(x)) > max_abs:
        raise DivergenceError("state diverged", t=t, state=x)


def integrate_fixed(
    f: Rhs,
    x0: np.ndarray,
    t_end: float,
    dt: float,
    *,
    method: str = "rk4",
    t0: float = 0.0,
    max_abs: float = 1e6,
    callback: Callable[[float, np.ndarray], None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate ``xdot = f(t, x)`` from ``t0`` to ``t_end`` with a fixed step ``dt``.

    Returns
    -------
    t : ndarray, shape (n_steps + 1,), s
    x : ndarray, shape (n_steps + 1, n_states)
    """
    v.positive("dt", dt, "s")
    v.choice("method", method, INTEGRATORS)
    n = round((t_end - t0) / dt)
    if n < 1 or not np.isclose(t0 + n * dt, t_end, rtol=0, atol=1e-9 * max(1.0, abs(t_end))):
        raise v.ParameterError(
            f"duration t_end - t0 must be a positive whole number of steps dt = {dt:g} s, "
            f"got {t_end - t0:g} s"
        )
    step = INTEGRATORS[method]
    xs = np.empty((n + 1, np.size(x0)))
    xs[0] = x0
    ts = t0 + dt * np.arange(n + 1)
    x = np.asarray(x0, dtype=float).copy()
    _check(t0, x, max_abs)
    for i in range(n):
        x = step(f, ts[i], x, dt)
        _check(ts[i + 1], x, max_abs)
        xs[i + 1] = x
        if callback is not None:
            callback(ts[i + 1], x)
    return ts, xs


def integrate_adaptive(
    f: Rhs,
    x0: np.ndarray,
    t_eval: np.ndarray,
    *,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    method: str = "DOP853",
    max_abs: float = 1e6,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate with an adaptive SciPy method, returning the state at ``t_eval``.

    Returns
    -------
    t : ndarray, shape (n_t,), s
    x : ndarray, shape (n_t, n_states)
    """
    from scipy.integrate import solve_ivp

    t_eval = np.asarray(t_eval, dtype=float)
    last: dict[str, object] = {"t": float(t_eval[0]), "x": np.asarray(x0, float)}

    def guarded(t: float, x: np.ndarray) -> np.ndarray:
        _check(t, x, max_abs)
        last["t"], last["x"] = t, x
        dx = f(t, x)
        if not np.all(np.isfinite(dx)):
            raise DivergenceError("state derivative is not finite", t=t, state=x)
        return dx

    sol = solve_ivp(
        guarded, (t_eval[0], t_eval[-1]), x0, t_eval=t_eval, rtol=rtol, atol=atol, method=method
    )
    if not sol.success:
        raise SimulationError(
            f"adaptive integration failed at t = {last['t']:.6g} s: {sol.message}"
        )
    return sol.t, sol.y.T
