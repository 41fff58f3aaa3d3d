"""Closed-loop tracking of the gait by the tail (paper Figs 10–12).

:func:`track` plays the design's joint table at frequency f as the microcontroller plays it
(a new row every T / M, held: ``reference="hold"``) or smoothed (``"fourier"``), runs a
controller from :data:`caranx.control.base.CONTROLLERS` at ``control_dt``, passes its torque
through each servo motor's torque-speed envelope (:func:`caranx.control.servo.torque_envelope`)
and integrates the fixed-head tail (:mod:`caranx.dynamics.tail`) with classic RK4 at ``dt``
(input held over a step). The tail starts at the smooth gait's posture and rate at t = 0.

Two engines compute the same thing: ``"compiled"`` (default; one numba loop over the
kernels of the tail, the PID and the servo model) and ``"reference"`` (readable Python over
the controller classes, ``TailModel.rhs`` and :func:`caranx.simulate.integrators.rk4_step`);
a test holds them equal. A state that stops being finite or exceeds ``max_abs`` raises
:class:`~caranx.errors.DivergenceError` with the time and the state.

Metrics per joint (over ``t >= settle_periods T``): RMS and peak error against the reference
that was fed (``rms_error_deg``, ``peak_error_deg``) and against the smooth gait
(``rms_error_smooth_deg``, ``peak_error_smooth_deg``), the phase lag of the joint's first
harmonic behind the gait's (``phase_lag_deg``, ``phase_lag_ms``), and the fraction of time the
envelope clipped the controller's torque (``torque_saturation_fraction``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from caranx import _validate as v
from caranx.errors import DivergenceError, ParameterError

__all__ = ["ENGINES", "REFERENCES", "TrackingResult", "track", "tracking_metrics"]

ENGINES = ("compiled", "reference")
REFERENCES = ("hold", "fourier")
_KIND_CODE = {"pid": 0, "paper": 1, "lqr": 2, "servo": 3}


@dataclass(frozen=True)
class TrackingResult:
    """A closed-loop tracking run (time-first arrays).

    Attributes
    ----------
    t : ndarray (n_t,), s
    q, qd : ndarray (n_t, N), rad, rad/s — the joint states
    q_ref : ndarray (n_t, N), rad — the reference fed to the controller
    q_gait : ndarray (n_t, N), rad — the smooth gait (Fourier interpolation of the table)
    u_cmd : ndarray (n_t, N), N m — the controller's torque demand
    tau : ndarray (n_t, N), N m — the torque applied (after the motor envelope)
    joint_names : tuple of str
    inputs : dict — what produced the run (design, controller and its gains, f, dt, ...)
    metrics : dict — per-joint metrics (lists of length N) and scalars
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    q_gait: np.ndarray
    u_cmd: np.ndarray
    tau: np.ndarray
    joint_names: tuple[str, ...]
    inputs: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)

    _ARRAYS = ("t", "q", "qd", "q_ref", "q_gait", "u_cmd", "tau")

    @property
    def error(self) -> np.ndarray:
        """``q_ref - q`` (n_t, N), rad."""
        return self.q_ref - self.q

    def save(self, path: str | Path) -> Path:
        """Write the run to a ``.npz`` file (arrays + JSON of names, inputs, metrics)."""
        from caranx._io import save_npz

        arrays = {k: getattr(self, k) for k in self._ARRAYS}
        return save_npz(
            path,
            arrays,
            {"joint_names": list(self.joint_names), "inputs": self.inputs, "metrics": self.metrics},
        )

    @classmethod
    def load(cls, path: str | Path) -> TrackingResult:
        """Read a run written by :meth:`save`."""
        from caranx._io import load_npz

        arrays, meta = load_npz(path, cls._ARRAYS, what="a tracking result")
        return cls(
            **arrays,
            joint_names=tuple(meta["joint_names"]),
            inputs=meta["inputs"],
            metrics=meta["metrics"],
        )

    def to_csv(self, path: str | Path, *, deg: bool = True) -> Path:
        """Write a CSV: t and, per joint, q, q_ref, q_gait, error (deg or rad), tau (N m)."""
        from caranx._io import atomic_write_text

        s = 180.0 / math.pi if deg else 1.0
        unit = "deg" if deg else "rad"
        cols, head = [self.t], ["t_s"]
        for j, name in enumerate(self.joint_names):
            cols += [
                self.q[:, j] * s,
                self.q_ref[:, j] * s,
                self.q_gait[:, j] * s,
                self.error[:, j] * s,
                self.tau[:, j],
            ]
            head += [
                f"{name}_{unit}",
                f"{name}_ref_{unit}",
                f"{name}_gait_{unit}",
                f"{name}_error_{unit}",
                f"tau{j + 1}_nm",
            ]
        data = np.column_stack(cols)
        lines = [",".join(head)] + [",".join(f"{x:.9g}" for x in row) for row in data]
        return atomic_write_text(path, "\n".join(lines) + "\n")


def tracking_metrics(
    res_t: np.ndarray,
    q: np.ndarray,
    q_ref: np.ndarray,
    q_gait: np.ndarray,
    saturated: np.ndarray,
    *,
    period_s: float,
    settle_periods: float = 1.0,
) -> dict[str, Any]:
    """Per-joint metrics over ``t >= settle_periods T`` (see the module docstring)."""
    t0 = settle_periods * period_s
    mask = res_t >= t0 - 1e-12
    if np.count_nonzero(mask) < 2:
        raise ParameterError(
            f"duration must exceed settle_periods x T = {t0:g} s to measure the tracking, "
            f"got {res_t[-1]:g} s"
        )
    e = (q_ref - q)[mask]
    es = (q_gait - q)[mask]
    d = 180.0 / math.pi
    out: dict[str, Any] = {
        "window_s": [float(res_t[mask][0]), float(res_t[-1])],
        "rms_error_deg": (np.sqrt(np.mean(e**2, axis=0)) * d).tolist(),
        "peak_error_deg": (np.max(np.abs(e), axis=0) * d).tolist(),
        "rms_error_smooth_deg": (np.sqrt(np.mean(es**2, axis=0)) * d).tolist(),
        "peak_error_smooth_deg": (np.max(np.abs(es), axis=0) * d).tolist(),
        "torque_saturation_fraction": np.mean(saturated[mask], axis=0).tolist(),
    }
    # phase lag of the first harmonic over whole periods of the window
    tw = res_t[mask]
    n_per = math.floor((tw[-1] - tw[0]) / period_s + 1e-9)
    if n_per >= 1:
        sel = tw < tw[0] + n_per * period_s - 1e-12
        ph = np.exp(-2j * math.pi * tw[sel] / period_s)
        zq = ph @ q[mask][sel]
        zg = ph @ q_gait[mask][sel]
        lag = np.angle(zg / zq)  # > 0: the joint lags the gait
        out["phase_lag_deg"] = np.degrees(lag).tolist()
        out["phase_lag_ms"] = (lag / (2 * math.pi) * period_s * 1e3).tolist()
    else:
        out["phase_lag_deg"] = [None] * q.shape[1]  # the window holds no whole period
        out["phase_lag_ms"] = [None] * q.shape[1]
    return out


def track(
    design: Any,
    *,
    controller: str = "paper",
    f: float | None = 1.0,
    duration: float | None = None,
    dt: float = 1e-3,
    control_dt: float | None = None,
    reference: str = "hold",
    drag: str = "per_link",
    engine: str = "compiled",
    settle_periods: float = 1.0,
    max_abs: float = 1e3,
    controller_options: dict[str, Any] | None = None,
    model: Any = None,
) -> TrackingResult:
    """Simulate the tail tracking the gait in closed loop.

    Parameters
    ----------
    design : Design
    controller : {"paper", "pid", "lqr", "servo"}
    f : float or None
        Tail-beat frequency (Hz); ``None`` keeps the gait's. Default 1 Hz (the paper's).
    duration : float, optional
        Simulated time (s); default 3 periods.
    dt : float
        Physics step (s), default 1 ms.
    control_dt : float, optional
        Controller sample period (s), a whole multiple of ``dt``; default ``dt``.
    reference : {"hold", "fourier"}
        The table held row by row (firmware) or smoothly interpolated.
    drag : {"per_link", "lumped", "none"}
    engine : {"compiled", "reference"}
    settle_periods : float
        Periods left out of the metrics (start-up transient).
    max_abs : float
        A state entry beyond this (rad or rad/s) counts as divergence.
    controller_options : dict, optional
        Passed to the controller factory (gains, poles, ...); or give a ready
        :class:`~caranx.control.base.Controller` as ``controller_options={"instance": c}``.
    model : TailModel, optional
        The plant (default built from the design with ``drag``).
    """
    from caranx.control.base import Controller, make_controller
    from caranx.dynamics.tail import TailModel
    from caranx.table import joint_table

    v.choice("engine", engine, ENGINES)
    v.choice("reference", reference, REFERENCES)
    if f is not None:
        design = design.with_overrides(f=v.positive("f", f, "Hz"))
    dt = v.positive("dt", dt, "s")
    cdt = dt if control_dt is None else v.positive("control_dt", control_dt, "s")
    every = round(cdt / dt)
    if every < 1 or abs(every * dt - cdt) > 1e-9 * cdt:
        raise ParameterError(f"control_dt must be a whole multiple of dt = {dt:g} s, got {cdt:g} s")
    table = joint_table(design)
    T = table.period_s
    duration = 3.0 * T if duration is None else v.positive("duration", duration, "s")
    n_steps = round(duration / dt)
    if n_steps < 1:
        raise ParameterError(
            f"duration must be at least one step dt = {dt:g} s, got {duration:g} s"
        )
    plant = model if model is not None else TailModel.from_design(design, drag=drag)
    plant.check_mass_matrix()
    n = plant.n_links
    opts = dict(controller_options or {})
    ctrl = opts.pop("instance", None)
    if ctrl is None:
        ctrl = make_controller(controller, design, None, dt=cdt, **opts)
    elif not isinstance(ctrl, Controller):
        raise ParameterError("controller_options['instance'] must be a Controller")
    ctrl.reset()
    t = np.arange(n_steps + 1) * dt
    q_ref, qd_ref, _ = table.at(t, kind=reference)
    q_gait, qd_gait, _ = table.at(t, kind="fourier")
    x0 = np.concatenate([q_gait[0], qd_gait[0]])
    servos = design.fish.servos
    if engine == "reference":
        xs, ucmd, tau = _run_reference(plant, ctrl, servos, x0, t, q_ref, qd_ref, every, max_abs)
    else:
        xs, ucmd, tau = _run_compiled(plant, ctrl, servos, x0, t, q_ref, qd_ref, every, max_abs)
    sat = np.abs(ucmd - tau) > 1e-12
    metrics = tracking_metrics(
        t, xs[:, :n], q_ref, q_gait, sat, period_s=T, settle_periods=settle_periods
    )
    inputs = {
        "design": design.name,
        "controller": ctrl.describe(),
        "f_hz": design.gait.wave.f,
        "duration_s": float(t[-1]),
        "dt_s": dt,
        "control_dt_s": cdt,
        "reference": reference,
        "drag": plant.params.drag,
        "engine": engine,
        "settle_periods": settle_periods,
        "M": table.M,
    }
    return TrackingResult(
        t,
        xs[:, :n],
        xs[:, n:],
        q_ref,
        q_gait,
        ucmd,
        tau,
        tuple(f"q{j + 1}" for j in range(n)),
        inputs,
        metrics,
    )


def _run_reference(plant, ctrl, servos, x0, t, q_ref, qd_ref, every, max_abs):  # type: ignore[no-untyped-def]
    from caranx.control.servo import torque_envelope
    from caranx.simulate.integrators import rk4_step

    n = plant.n_links
    N = t.size
    xs = np.empty((N, 2 * n))
    ucmd = np.empty((N, n))
    tau = np.empty((N, n))
    x = x0.copy()
    u = np.zeros(n)
    for k in range(N):
        xs[k] = x
        if not np.all(np.isfinite(x)) or np.max(np.abs(x)) > max_abs:
            raise DivergenceError("closed loop diverged", t=t[k], state=x)
        if k % every == 0:
            u = ctrl.update(t[k], x, np.concatenate([q_ref[k], qd_ref[k]]))
        ucmd[k] = u
        tau[k] = torque_envelope(u, x[n:], servos)
        if k + 1 < N:
            tk = tau[k]
            x = rk4_step(lambda tt, xx, tk=tk: plant.rhs(tt, xx, tk), t[k], x, t[1] - t[0])
    return xs, ucmd, tau


def _run_compiled(plant, ctrl, servos, x0, t, q_ref, qd_ref, every, max_abs):  # type: ignore[no-untyped-def]
    from caranx.control.servo import servo_params_array

    n = plant.n_links
    kind = _KIND_CODE.get(ctrl.kind)
    if kind is None:
        raise ParameterError(
            f"engine 'compiled' does not know controller kind {ctrl.kind!r}; use engine='reference'"
        )
    K = np.zeros((n, 2 * n))
    Ki = np.zeros((n, n))
    pid_gains = np.zeros((n, 6))
    pid_state = np.zeros((n, 4))
    servo_state = np.zeros((n, 4))
    z = np.zeros(n)
    if ctrl.kind in ("pid", "paper"):
        pid_gains = ctrl.pid.gains.copy()
        pid_state = ctrl.pid.kernel_state()
    if ctrl.kind == "paper":
        K = ctrl.K.copy()
    if ctrl.kind == "lqr":
        K, Ki, z = ctrl.Kx.copy(), ctrl.Ki.copy(), ctrl.z.copy()
    if ctrl.kind == "servo":
        servo_state = ctrl.kernel_state()
        sparams = ctrl.params.copy()
    else:
        sparams = servo_params_array(servos)
    N = t.size
    xs = np.empty((N, 2 * n))
    ucmd = np.empty((N, n))
    tau = np.empty((N, n))
    loop = _compiled_loop()
    bad = loop(
        kind,
        x0.copy(),
        t,
        q_ref,
        qd_ref,
        every,
        max_abs,
        K,
        Ki,
        z,
        pid_gains,
        pid_state,
        servo_state,
        sparams,
        *plant.kernel_args(),
        xs,
        ucmd,
        tau,
    )
    if bad >= 0:
        raise DivergenceError("closed loop diverged", t=t[bad], state=xs[bad])
    return xs, ucmd, tau


def _compiled_loop() -> Any:
    from caranx.simulate._track_kernel import loop

    return loop
