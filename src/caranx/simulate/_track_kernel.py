"""The compiled (numba) closed-loop tracking loop of :mod:`caranx.simulate.track`.

Imported only when the compiled engine runs (numba compiles or loads its cache then). The
kernels are the same Python functions as the readable classes use (:mod:`caranx.control.pid`,
:mod:`caranx.control.servo`, :mod:`caranx.dynamics.tail`), compiled here as module globals so
that numba can cache the loop on disk.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from caranx.control.pid import _pid_kernel_py
from caranx.control.servo import _envelope_py, _servo_py
from caranx.dynamics.tail import _qdd_py

_pid = njit(cache=True, nogil=True)(_pid_kernel_py)
_servo = njit(cache=True, nogil=True)(_servo_py)
_env = njit(cache=True, nogil=True)(_envelope_py)
_qdd = njit(cache=True, nogil=True)(_qdd_py)


@njit(cache=True, nogil=True)
def loop(
    kind,
    x,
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
    L,
    mu,
    I,
    A,
    kdrag,
    l,
    scal,
    arm,
    xs,
    ucmd,
    tau,
):  # type: ignore[no-untyped-def]
    n = x.shape[0] // 2
    N = t.shape[0]
    h = t[1] - t[0]
    u = np.zeros(n)
    e = np.empty(n)
    v = np.empty(n)
    tk = np.empty(n)
    a1 = np.empty(n)
    a2 = np.empty(n)
    a3 = np.empty(n)
    a4 = np.empty(n)
    xt = np.empty(2 * n)
    k2q = np.empty(n)
    k3q = np.empty(n)
    k4q = np.empty(n)
    for k in range(N):
        for i in range(2 * n):
            xs[k, i] = x[i]
        for i in range(2 * n):
            if not np.isfinite(x[i]) or abs(x[i]) > max_abs:
                return k
        if k % every == 0:
            dtc = h * every
            for j in range(n):
                e[j] = q_ref[k, j] - x[j]
            if kind == 0:
                _pid(pid_state, pid_gains, e, dtc, u)
            elif kind == 1:
                _pid(pid_state, pid_gains, e, dtc, v)
                for j in range(n):
                    acc = v[j]
                    for i in range(n):
                        acc -= K[j, i] * (x[i] - q_ref[k, i]) + K[j, n + i] * (
                            x[n + i] - qd_ref[k, i]
                        )
                    u[j] = acc
            elif kind == 2:
                for j in range(n):
                    acc = 0.0
                    for i in range(n):
                        acc -= K[j, i] * (x[i] - q_ref[k, i]) + K[j, n + i] * (
                            x[n + i] - qd_ref[k, i]
                        )
                        acc -= Ki[j, i] * z[i]
                    u[j] = acc
                for j in range(n):
                    z[j] += (x[j] - q_ref[k, j]) * dtc
            else:
                _servo(servo_state, sparams, t[k], x[:n], x[n:], q_ref[k], u)
        _env(u, x[n:], sparams, tk)
        for j in range(n):
            ucmd[k, j] = u[j]
            tau[k, j] = tk[j]
        if k + 1 < N:
            # RK4 with the torque held
            _qdd(x[:n], x[n:], tk, L, mu, I, A, kdrag, l, scal, arm, a1)
            for i in range(n):
                xt[i] = x[i] + 0.5 * h * x[n + i]
                xt[n + i] = x[n + i] + 0.5 * h * a1[i]
            _qdd(xt[:n], xt[n:], tk, L, mu, I, A, kdrag, l, scal, arm, a2)
            for i in range(n):
                k2q[i] = xt[n + i]
            for i in range(n):
                xt[i] = x[i] + 0.5 * h * k2q[i]
                xt[n + i] = x[n + i] + 0.5 * h * a2[i]
            _qdd(xt[:n], xt[n:], tk, L, mu, I, A, kdrag, l, scal, arm, a3)
            for i in range(n):
                k3q[i] = xt[n + i]
            for i in range(n):
                xt[i] = x[i] + h * k3q[i]
                xt[n + i] = x[n + i] + h * a3[i]
            _qdd(xt[:n], xt[n:], tk, L, mu, I, A, kdrag, l, scal, arm, a4)
            for i in range(n):
                k4q[i] = xt[n + i]
            for i in range(n):
                x[i] = x[i] + h / 6.0 * (x[n + i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i])
            for i in range(n):
                x[n + i] = x[n + i] + h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])
    return -1
