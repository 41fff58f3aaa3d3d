"""Compiled (numba) hot loop of the free swimmer: the same arithmetic as
:mod:`caranx.swim.model`, in scalar loops without allocation per evaluation.

Everything here takes the packed arrays of :mod:`caranx.swim.params` and of
:mod:`caranx.swim.gait`; nothing here validates input (the public functions in
:mod:`caranx.swim.simulate` do). Status codes returned by the loops: ``-1`` finished; ``k >= 0``
the state stopped being finite (or exceeded ``max_abs``) after step k.

Integrator codes: 0 semi-implicit (symplectic) Euler, 1 Heun (RK2), 2 classic RK4.
Mode codes: 0 prescribed joints (kinematic), 1 actuated joints (servo torques).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from caranx.control.pid import pid_kernel as _pid_lazy
from caranx.control.servo import servo_kernel as _servo_lazy
from caranx.swim._kernel_layout import (
    G_A0,
    G_A1,
    G_AD0,
    G_F0,
    G_F1,
    G_FD0,
    G_HEAD,
    G_PH0,
    G_T0,
    G_TAU,
)
from caranx.swim.params import (
    AREA,
    COM,
    INERTIA,
    M0,
    M1,
    M2,
    MAFT,
    MASS,
    MFORE,
    PERIM,
    S_AREA_L,
    S_CD,
    S_CDL,
    S_CF,
    S_CURX,
    S_CURY,
    S_DAMP,
    S_HEADL,
    S_PAPER,
    S_REACT,
    S_RESIST,
    S_RHO,
    SPAN,
    XAFT,
    XFORE,
)

#: issue 3's hobby-servo tick (50 Hz latched command, position loop, torque-speed envelope)
_servo_tick = _servo_lazy.compiled
#: issue 3's discrete PID tick (filtered derivative, clamping anti-windup, saturation)
_pid_tick = _pid_lazy.compiled

# Re-association and contraction only: no "no-NaN" assumption, so divergence checks survive.
_FAST = {"contract", "reassoc", "arcp"}
_SQ06 = math.sqrt(0.6)
_GX = (-_SQ06, 0.0, _SQ06)
_GW = (5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0)


def make_work(n_links: int) -> tuple:
    """Scratch arrays for one simulation (reused by every evaluation)."""
    n = n_links + 3
    nb = n_links + 1
    return (
        np.zeros((n, n)),  # M
        np.zeros(n),  # rhs / Q
        np.zeros((nb + 1, 2)),  # points
        np.zeros((nb + 1, 2)),  # point velocities
        np.zeros((nb + 1, 2)),  # point bias accelerations
        np.zeros((nb, 4)),  # t_x, t_y, n_x, n_y
        np.zeros(nb),  # omega
        np.zeros((nb, 6)),  # com x, y, vx, vy, bias ax, ay
        np.zeros((n, n)),  # sub-matrix for the solve
        np.zeros(n),  # sub rhs
        np.zeros(n, dtype=np.int64),  # free index list
        np.zeros((n, 4)),  # Jacobian columns of one body
    )


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def _kin(q, qd, bodies, pts, vel, bia, tn, om, com):
    nb = bodies.shape[0]
    phi = q[2] + math.pi
    w = qd[2]
    pts[0, 0] = q[0]
    pts[0, 1] = q[1]
    vel[0, 0] = qd[0]
    vel[0, 1] = qd[1]
    bia[0, 0] = 0.0
    bia[0, 1] = 0.0
    for b in range(nb):
        if b >= 1:
            phi += q[2 + b]
            w += qd[2 + b]
        c = math.cos(phi)
        s = math.sin(phi)
        tn[b, 0] = c
        tn[b, 1] = s
        tn[b, 2] = -s
        tn[b, 3] = c
        om[b] = w
        sp = bodies[b, SPAN]
        pts[b + 1, 0] = pts[b, 0] + sp * c
        pts[b + 1, 1] = pts[b, 1] + sp * s
        vel[b + 1, 0] = vel[b, 0] - sp * w * s
        vel[b + 1, 1] = vel[b, 1] + sp * w * c
        bia[b + 1, 0] = bia[b, 0] - sp * w * w * c
        bia[b + 1, 1] = bia[b, 1] - sp * w * w * s
        co = bodies[b, COM]
        com[b, 0] = pts[b, 0] + co * c
        com[b, 1] = pts[b, 1] + co * s
        com[b, 2] = vel[b, 0] - co * w * s
        com[b, 3] = vel[b, 1] + co * w * c
        com[b, 4] = bia[b, 0] - co * w * w * c
        com[b, 5] = bia[b, 1] - co * w * w * s


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def _point_force(Q, pts, px, py, nang, fx, fy):
    """Add the generalised force of a world force (fx, fy) at (px, py) moved by the first
    ``nang`` angle coordinates (psi, q_1, ...)."""
    Q[0] += fx
    Q[1] += fy
    for i in range(nang):
        rx = px - pts[i, 0]
        ry = py - pts[i, 1]
        Q[2 + i] += rx * fy - ry * fx


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def _resistive_normal(segs, k0, b, wc, omg, rho, cd):
    """Normal resistive force and moment on body b; segments are sorted by body and body b's
    start at row k0. Returns (F, T, next k0)."""
    F = 0.0
    T = 0.0
    k = k0
    nseg = segs.shape[0]
    while k < nseg and int(segs[k, 0]) == b:
        x0 = segs[k, 1]
        x1 = segs[k, 2]
        h0 = segs[k, 3]
        h1 = segs[k, 4]
        slope = (h1 - h0) / (x1 - x0)
        xr = x1
        split = False
        if omg != 0.0:
            xr = -wc / omg
            if x0 < xr < x1:
                split = True
        npieces = 2 if split else 1
        for piece in range(npieces):
            a = x0
            c = x1
            if split:
                if piece == 0:
                    c = xr
                else:
                    a = xr
            half = 0.5 * (c - a)
            for gi in range(3):
                xi = a + (_GX[gi] + 1.0) * half
                hh = h0 + slope * (xi - x0)
                w = wc + omg * xi
                f = -0.5 * rho * cd * hh * abs(w) * w
                F += half * _GW[gi] * f
                T += half * _GW[gi] * f * xi
        k += 1
    return F, T, k


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def accel(
    q,
    qd,
    qdd,
    free,
    tau,
    mdiag,
    bodies,
    segs,
    sc,
    ext_body,
    ext_loc,
    ext_force,
    work,
    applied,
    full,
):
    """Solve the free accelerations in place in ``qdd`` (known entries kept) and write the
    generalised force needed on the known coordinates into ``applied``. With ``full`` false
    only the rows of M up to the last free coordinate are built and ``applied`` is not
    computed (the prescribed-mode step needs only the head rows).

    ``mdiag`` (n,) is added to the diagonal of M for the solve only: the implicit part of the
    servo loop (``kp dt^2 + kd dt``) in the semi-implicit step; zeros otherwise."""
    M, Q, pts, vel, bia, tn, om, com, S, r, idx, cols = work
    nb = bodies.shape[0]
    n = nb + 2
    N = nb - 1
    _kin(q, qd, bodies, pts, vel, bia, tn, om, com)
    for i in range(n):
        Q[i] = tau[i]
        for j in range(n):
            M[i, j] = 0.0
    rmax = n
    if not full:
        rmax = 0
        for i in range(n):
            if free[i]:
                rmax = i + 1
    react = sc[S_REACT] != 0.0
    resist = sc[S_RESIST] != 0.0
    rho = sc[S_RHO]
    cux = sc[S_CURX]
    cuy = sc[S_CURY]
    # h is accumulated into Q with a minus sign: Q <- Q - h
    kseg = 0
    for b in range(nb):
        tx, ty, nx, ny = tn[b, 0], tn[b, 1], tn[b, 2], tn[b, 3]
        cx, cy = com[b, 0], com[b, 1]
        ax, ay = com[b, 4], com[b, 5]
        m = bodies[b, MASS]
        inertia = bodies[b, INERTIA]
        na = b + 1  # angle coordinates moving this body: psi, q_1..q_b
        m0 = bodies[b, M0] if react else 0.0
        m1 = bodies[b, M1] if react else 0.0
        m2 = bodies[b, M2] if react else 0.0
        an_bias = nx * ax + ny * ay
        # columns: 0 -> (1, 0), 1 -> (0, 1), 2 + i -> perp(C - pivot_i); per column the
        # CoM Jacobian (jx, jy), its normal part g = n . J and the angular part e
        nc = na + 2
        cols[0, 0], cols[0, 1], cols[0, 2], cols[0, 3] = 1.0, 0.0, nx, 0.0
        cols[1, 0], cols[1, 1], cols[1, 2], cols[1, 3] = 0.0, 1.0, ny, 0.0
        for c_ in range(2, nc):
            px = cx - pts[c_ - 2, 0]
            py = cy - pts[c_ - 2, 1]
            cols[c_, 0] = -py
            cols[c_, 1] = px
            cols[c_, 2] = tx * px + ty * py
            cols[c_, 3] = 1.0
        ie = inertia + m2
        for r_ in range(min(nc, rmax)):
            jrx, jry, gr, er = cols[r_, 0], cols[r_, 1], cols[r_, 2], cols[r_, 3]
            Q[r_] -= m * (jrx * ax + jry * ay) + (m0 * gr + m1 * er) * an_bias
            a1 = m * jrx
            a2 = m * jry
            a3 = m0 * gr + m1 * er
            a4 = m1 * gr + ie * er
            for c_ in range(r_, nc):
                M[r_, c_] += (
                    a1 * cols[c_, 0] + a2 * cols[c_, 1] + a3 * cols[c_, 2] + a4 * cols[c_, 3]
                )
        # body wrench (world force at the CoM and moment)
        vx = com[b, 2] - cux
        vy = com[b, 3] - cuy
        u = tx * vx + ty * vy
        wc = nx * vx + ny * vy
        w = om[b]
        Fx = 0.0
        Fy = 0.0
        T = 0.0
        if react:
            mf, ma = bodies[b, MFORE], bodies[b, MAFT]
            xf, xa = bodies[b, XFORE], bodies[b, XAFT]
            d_m = ma - mf
            d_mx = ma * xa - mf * xf
            d_mxx = ma * xa * xa - mf * xf * xf
            Ft = w * (m0 * wc + m1 * w)
            Fn = 2.0 * w * u * m0 + u * (wc * d_m + w * (d_mx - m0))
            T += 2.0 * w * u * m1 + u * (wc * (d_mx - m0) + w * (d_mxx - 2.0 * m1))
            Fx += Ft * tx + Fn * nx
            Fy += Ft * ty + Fn * ny
        if resist:
            Fn, Tn, kseg = _resistive_normal(segs, kseg, b, wc, w, rho, sc[S_CD])
            Ft = -0.5 * rho * sc[S_CF] * bodies[b, PERIM] * abs(u) * u
            Fx += Ft * tx + Fn * nx
            Fy += Ft * ty + Fn * ny
            T += Tn
        if sc[S_PAPER] != 0.0 and b >= 1:
            Fn = -0.5 * sc[S_CD] * rho * bodies[b, AREA] * abs(wc) * wc
            Fx += Fn * nx
            Fy += Fn * ny
        if sc[S_HEADL] != 0.0 and b == 0:
            sp = math.sqrt(vx * vx + vy * vy)
            k = -0.5 * sc[S_CDL] * rho * sc[S_AREA_L] * sp
            Fx += k * vx
            Fy += k * vy
        _point_force(Q, pts, cx, cy, na, Fx, Fy)
        for i in range(na):
            Q[2 + i] += T
    if react:
        for j in range(1, N + 1):
            vx = vel[j, 0] - cux
            vy = vel[j, 1] - cuy
            uf = tn[j - 1, 0] * vx + tn[j - 1, 1] * vy
            wf = tn[j - 1, 2] * vx + tn[j - 1, 3] * vy
            ua = tn[j, 0] * vx + tn[j, 1] * vy
            wa = tn[j, 2] * vx + tn[j, 3] * vy
            kf = uf * bodies[j - 1, MAFT] * wf
            ka = ua * bodies[j, MFORE] * wa
            fx = ka * tn[j, 2] - kf * tn[j - 1, 2]
            fy = ka * tn[j, 3] - kf * tn[j - 1, 3]
            _point_force(Q, pts, pts[j, 0], pts[j, 1], j, fx, fy)
        vx = vel[N + 1, 0] - cux
        vy = vel[N + 1, 1] - cuy
        wt = tn[N, 2] * vx + tn[N, 3] * vy
        k = -0.5 * bodies[N, MAFT] * wt * wt
        _point_force(Q, pts, pts[N + 1, 0], pts[N + 1, 1], N + 1, k * tn[N, 0], k * tn[N, 1])
    damp = sc[S_DAMP]
    for j in range(3, n):
        Q[j] -= damp * qd[j]
    for e in range(ext_body.shape[0]):
        b = ext_body[e]
        # ext_loc: offset from body b's CoM in its (t, n) frame
        px = com[b, 0] + ext_loc[e, 0] * tn[b, 0] + ext_loc[e, 1] * tn[b, 2]
        py = com[b, 1] + ext_loc[e, 0] * tn[b, 1] + ext_loc[e, 1] * tn[b, 3]
        _point_force(Q, pts, px, py, b + 1, ext_force[e, 0], ext_force[e, 1])
    # symmetrise
    for i in range(rmax):
        for j in range(i + 1, n):
            M[j, i] = M[i, j]
    # rhs = Q - h - M qdd_known
    nf = 0
    for i in range(n):
        if free[i]:
            idx[nf] = i
            nf += 1
    for a in range(nf):
        i = idx[a]
        s = Q[i]
        for j in range(n):
            if not free[j]:
                s -= M[i, j] * qdd[j]
        r[a] = s
        for c in range(nf):
            S[a, c] = M[i, idx[c]]
        S[a, a] += mdiag[i]
    # Cholesky in place (lower), then two triangular solves
    for a in range(nf):
        s = S[a, a]
        for k in range(a):
            s -= S[a, k] * S[a, k]
        d = math.sqrt(s) if s > 0.0 else math.nan
        S[a, a] = d
        for c in range(a + 1, nf):
            s2 = S[c, a]
            for k in range(a):
                s2 -= S[c, k] * S[a, k]
            S[c, a] = s2 / d
    for a in range(nf):
        s = r[a]
        for k in range(a):
            s -= S[a, k] * r[k]
        r[a] = s / S[a, a]
    for a in range(nf - 1, -1, -1):
        s = r[a]
        for k in range(a + 1, nf):
            s -= S[k, a] * r[k]
        r[a] = s / S[a, a]
    for a in range(nf):
        qdd[idx[a]] = r[a]
    if not full:
        return
    for i in range(n):
        if free[i]:
            applied[i] = 0.0
        else:
            s = -Q[i]
            for j in range(n):
                s += M[i, j] * qdd[j]
            applied[i] = s


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def _ramp(x0, x1, xd0, s, e, tau):
    """Critically damped ramp: value, rate, acceleration (see caranx.swim.gait)."""
    A = x0 - x1
    B = A + tau * xd0
    x = x1 + (A + B * s) * e
    xd = (B - A - B * s) * e / tau
    xdd = (A - 2.0 * B + B * s) * e / (tau * tau)
    return x, xd, xdd


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def gait_eval(t, g, cr, ci, N, q, qd, qdd):
    """Joint reference at time t into q[3:], qd[3:], qdd[3:] (see caranx.swim.gait)."""
    tau = g[G_TAU]
    s = (t - g[G_T0]) / tau
    e = math.exp(-s)
    f, fdot, _ = _ramp(g[G_F0], g[G_F1], g[G_FD0], s, e, tau)
    A = g[G_F0] - g[G_F1]
    B = A + tau * g[G_FD0]
    ph = g[G_PH0] + g[G_F1] * (t - g[G_T0]) + tau * (A * (1.0 - e) + B * (1.0 - (1.0 + s) * e))
    a, ad, add = _ramp(g[G_A0], g[G_A1], g[G_AD0], s, e, tau)
    ang = 2.0 * math.pi * (ph - math.floor(ph))
    c1 = math.cos(ang)
    s1 = math.sin(ang)
    H = cr.shape[0]
    # Theta, dTheta/dphi and d2Theta/dphi2 per joint (in q, qd, qdd), then the chain rule
    for j in range(N):
        q[3 + j] = 0.0
        qd[3 + j] = 0.0
        qdd[3 + j] = 0.0
    ch = 1.0
    sh = 0.0
    for h in range(H):
        wh = 2.0 * math.pi * h
        for j in range(N):
            th = cr[h, j] * ch - ci[h, j] * sh
            q[3 + j] += th
            qd[3 + j] += wh * (-cr[h, j] * sh - ci[h, j] * ch)
            qdd[3 + j] -= wh * wh * th
        ch, sh = ch * c1 - sh * s1, sh * c1 + ch * s1
    for j in range(N):
        th = q[3 + j]
        dth = qd[3 + j]
        ddth = qdd[3 + j]
        q[3 + j] = a * th
        qd[3 + j] = ad * th + a * dth * f
        qdd[3 + j] = add * th + 2.0 * ad * dth * f + a * (ddth * f * f + dth * fdot)
    for j in range(N):
        b, bd, bdd = _ramp(g[G_HEAD + j], g[G_HEAD + N + j], g[G_HEAD + 2 * N + j], s, e, tau)
        q[3 + j] += b
        qd[3 + j] += bd
        qdd[3 + j] += bdd


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def _deriv(
    t,
    x,
    dx,
    mode,
    free,
    g,
    cr,
    ci,
    servo,
    tau,
    bodies,
    segs,
    sc,
    ext_body,
    ext_loc,
    ext_force,
    work,
    qref,
    qdref,
    qddref,
    tref,
    qdd,
    applied,
    mdiag,
    hdt,
    full,
    smodel,
    sparams,
    sstate,
):
    """State derivative dx of x = [q, qd]. In prescribed mode the joint entries of x are
    overwritten by the gait first. Returns nothing; ``qdd``/``applied`` hold the solve.

    ``hdt > 0`` makes the servo loop linearly implicit for a semi-implicit Euler step of
    that size: an unsaturated servo's torque is evaluated at the end of the step,
    ``tau(t + h) = tau - kp h qd - (kp h^2 + kd h) qdd``, which keeps the stiff servo loop on
    a caudal fin's small effective inertia stable at a 1 ms step.

    ``smodel`` 0: the PD servo of ``servo``; 1: issue 3's hobby servo, whose duty was latched
    by :func:`caranx.control.servo.servo_kernel` at the step's start (``sstate[:, 3]``):
    ``tau = clip(ts duty - ts qd / w0, -ts, ts)`` with its back-EMF damping implicit;
    2: issue 3's PID (:func:`caranx.control.pid.pid_kernel`), ticked at the step's start on
    the angle error, its output (``sstate[:, 8]``) held and clipped to the motor's
    torque-speed envelope. Servo arrays: ``sparams`` (N, 20) = servo_params_array (14
    columns) then pid_gains_array (6); ``sstate`` (N, 9) = servo memory (4), PID memory (4),
    held PID torque (1)."""
    n = x.shape[0] // 2
    N = n - 3
    if tref[0] != t:  # the reference is cached for the last time it was evaluated at
        gait_eval(t, g, cr, ci, N, qref, qdref, qddref)
        tref[0] = t
    q = x[:n]
    qd = x[n:]
    for i in range(n):
        tau[i] = 0.0
        qdd[i] = 0.0
        mdiag[i] = 0.0
    if mode == 0:
        for j in range(3, n):
            q[j] = qref[j]
            qd[j] = qdref[j]
            qdd[j] = qddref[j]
    elif smodel == 2:
        for j in range(N):  # PID torque held since the step's tick, through the motor envelope
            ts = sparams[j, 12]
            r = qd[3 + j] / sparams[j, 13]
            hi = min(ts, ts * (1.0 - r))
            lo = max(-ts, -ts * (1.0 + r))
            tau[3 + j] = min(max(sstate[j, 8], lo), hi)
    elif smodel == 1:
        for j in range(N):
            ts = sparams[j, 12]
            c = ts / sparams[j, 13]
            u = ts * sstate[j, 3] - c * qd[3 + j]
            if -ts < u < ts:
                tau[3 + j] = u
                if hdt > 0.0:
                    mdiag[3 + j] = c * hdt
            else:
                tau[3 + j] = min(max(u, -ts), ts)
    else:
        for j in range(N):
            lo = servo[j, 3]
            hi = servo[j, 4]
            ref = min(max(qref[3 + j], lo), hi)
            u = servo[j, 0] * (ref - q[3 + j]) + servo[j, 1] * (qdref[3 + j] - qd[3 + j])
            tm = servo[j, 2]
            wm = servo[j, 5]
            up = tm * (1.0 - qd[3 + j] / wm)
            dn = -tm * (1.0 + qd[3 + j] / wm)
            up = min(max(up, -tm), tm)
            dn = min(max(dn, -tm), tm)
            if dn < u < up:
                tau[3 + j] = u
                if hdt > 0.0:
                    tau[3 + j] -= servo[j, 0] * hdt * qd[3 + j]
                    mdiag[3 + j] = servo[j, 0] * hdt * hdt + servo[j, 1] * hdt
            else:
                tau[3 + j] = min(max(u, dn), up)
    accel(
        q,
        qd,
        qdd,
        free,
        tau,
        mdiag,
        bodies,
        segs,
        sc,
        ext_body,
        ext_loc,
        ext_force,
        work,
        applied,
        full,
    )
    for i in range(n):
        dx[i] = qd[i]
        dx[n + i] = qdd[i]


@njit(cache=True, error_model="numpy")
def run(
    x,
    step0,
    dt,
    nsteps,
    rec_every,
    skip_first,
    mode,
    method,
    free,
    g,
    cr,
    ci,
    servo,
    bodies,
    segs,
    sc,
    ext_body,
    ext_loc,
    ext_force,
    max_abs,
    rec_t,
    rec_x,
    rec_qdd,
    rec_applied,
    rec_tau,
    smodel,
    sparams,
    sstate,
):
    """Advance ``x`` in place by ``nsteps`` fixed steps from global step ``step0`` (time
    ``step0 dt``); record at the global steps that are multiples of ``rec_every`` (the
    chunk's first state only when ``skip_first`` is 0). Returns the status code.

    With the hobby servo (``smodel == 1``) the servo is ticked at the start of a step when a
    frame or loop tick is due, with the gait's angle as its command; with the PID
    (``smodel == 2``) the PID is ticked at the start of every step (its sample period is dt).
    ``sstate`` (see :func:`_deriv`) is their memory, updated in place."""
    n = x.shape[0] // 2
    work = (
        np.zeros((n, n)),
        np.zeros(n),
        np.zeros((n - 1, 2)),
        np.zeros((n - 1, 2)),
        np.zeros((n - 1, 2)),
        np.zeros((n - 2, 4)),
        np.zeros(n - 2),
        np.zeros((n - 2, 6)),
        np.zeros((n, n)),
        np.zeros(n),
        np.zeros(n, dtype=np.int64),
        np.zeros((n, 4)),
    )
    k1 = np.zeros(2 * n)
    k2 = np.zeros(2 * n)
    k3 = np.zeros(2 * n)
    k4 = np.zeros(2 * n)
    xs = np.zeros(2 * n)
    qref = np.zeros(n)
    qdref = np.zeros(n)
    qddref = np.zeros(n)
    qdd = np.zeros(n)
    applied = np.zeros(n)
    tau = np.zeros(n)
    mdiag = np.zeros(n)
    sout = np.zeros(n - 3)
    err = np.zeros(n - 3)
    tref = np.full(1, np.nan)
    irec = 0
    t = step0 * dt
    for step in range(nsteps + 1):
        if (
            (step0 + step) % rec_every == 0
            and irec < rec_t.shape[0]
            and not (step == 0 and skip_first != 0)
        ):
            _deriv(
                t,
                x,
                k1,
                mode,
                free,
                g,
                cr,
                ci,
                servo,
                tau,
                bodies,
                segs,
                sc,
                ext_body,
                ext_loc,
                ext_force,
                work,
                qref,
                qdref,
                qddref,
                tref,
                qdd,
                applied,
                mdiag,
                0.0,
                True,
                smodel,
                sparams,
                sstate,
            )
            rec_t[irec] = t
            for i in range(2 * n):
                rec_x[irec, i] = x[i]
            for i in range(n):
                rec_qdd[irec, i] = qdd[i]
                rec_applied[irec, i] = applied[i]
                rec_tau[irec, i] = tau[i]
            irec += 1
        if step == nsteps:
            break
        if mode == 1 and smodel == 2:
            if tref[0] != t:
                gait_eval(t, g, cr, ci, n - 3, qref, qdref, qddref)
                tref[0] = t
            for j in range(n - 3):
                ref = min(max(qref[3 + j], sparams[j, 8]), sparams[j, 9])
                err[j] = ref - x[3 + j]
            _pid_tick(sstate[:, 4:8], sparams[:, 14:20], err, dt, sout)
            for j in range(n - 3):
                sstate[j, 8] = sout[j]
        if mode == 1 and smodel == 1:
            due = False  # the tick changes the servo's memory only when a frame or loop is due
            for j in range(n - 3):
                if t + 1e-9 >= sstate[j, 0] or t + 1e-9 >= sstate[j, 2]:
                    due = True
            if due:
                if tref[0] != t:
                    gait_eval(t, g, cr, ci, n - 3, qref, qdref, qddref)
                    tref[0] = t
                _servo_tick(sstate[:, :4], sparams[:, :14], t, x[3:n], x[n + 3 :], qref[3:], sout)
        if method == 0:
            _deriv(
                t,
                x,
                k1,
                mode,
                free,
                g,
                cr,
                ci,
                servo,
                tau,
                bodies,
                segs,
                sc,
                ext_body,
                ext_loc,
                ext_force,
                work,
                qref,
                qdref,
                qddref,
                tref,
                qdd,
                applied,
                mdiag,
                dt,
                False,
                smodel,
                sparams,
                sstate,
            )
            for i in range(n):
                x[n + i] += dt * k1[n + i]
                x[i] += dt * x[n + i]
        elif method == 1:
            for i in range(2 * n):
                xs[i] = x[i]
            _deriv(
                t,
                xs,
                k1,
                mode,
                free,
                g,
                cr,
                ci,
                servo,
                tau,
                bodies,
                segs,
                sc,
                ext_body,
                ext_loc,
                ext_force,
                work,
                qref,
                qdref,
                qddref,
                tref,
                qdd,
                applied,
                mdiag,
                0.0,
                False,
                smodel,
                sparams,
                sstate,
            )
            for i in range(2 * n):
                xs[i] = x[i] + dt * k1[i]
            _deriv(
                t + dt,
                xs,
                k2,
                mode,
                free,
                g,
                cr,
                ci,
                servo,
                tau,
                bodies,
                segs,
                sc,
                ext_body,
                ext_loc,
                ext_force,
                work,
                qref,
                qdref,
                qddref,
                tref,
                qdd,
                applied,
                mdiag,
                0.0,
                False,
                smodel,
                sparams,
                sstate,
            )
            for i in range(2 * n):
                x[i] += 0.5 * dt * (k1[i] + k2[i])
        else:
            for i in range(2 * n):
                xs[i] = x[i]
            _deriv(
                t,
                xs,
                k1,
                mode,
                free,
                g,
                cr,
                ci,
                servo,
                tau,
                bodies,
                segs,
                sc,
                ext_body,
                ext_loc,
                ext_force,
                work,
                qref,
                qdref,
                qddref,
                tref,
                qdd,
                applied,
                mdiag,
                0.0,
                False,
                smodel,
                sparams,
                sstate,
            )
            for i in range(2 * n):
                xs[i] = x[i] + 0.5 * dt * k1[i]
            _deriv(
                t + 0.5 * dt,
                xs,
                k2,
                mode,
                free,
                g,
                cr,
                ci,
                servo,
                tau,
                bodies,
                segs,
                sc,
                ext_body,
                ext_loc,
                ext_force,
                work,
                qref,
                qdref,
                qddref,
                tref,
                qdd,
                applied,
                mdiag,
                0.0,
                False,
                smodel,
                sparams,
                sstate,
            )
            for i in range(2 * n):
                xs[i] = x[i] + 0.5 * dt * k2[i]
            _deriv(
                t + 0.5 * dt,
                xs,
                k3,
                mode,
                free,
                g,
                cr,
                ci,
                servo,
                tau,
                bodies,
                segs,
                sc,
                ext_body,
                ext_loc,
                ext_force,
                work,
                qref,
                qdref,
                qddref,
                tref,
                qdd,
                applied,
                mdiag,
                0.0,
                False,
                smodel,
                sparams,
                sstate,
            )
            for i in range(2 * n):
                xs[i] = x[i] + dt * k3[i]
            _deriv(
                t + dt,
                xs,
                k4,
                mode,
                free,
                g,
                cr,
                ci,
                servo,
                tau,
                bodies,
                segs,
                sc,
                ext_body,
                ext_loc,
                ext_force,
                work,
                qref,
                qdref,
                qddref,
                tref,
                qdd,
                applied,
                mdiag,
                0.0,
                False,
                smodel,
                sparams,
                sstate,
            )
            for i in range(2 * n):
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        t = (step0 + step + 1) * dt
        if mode == 0 and (method != 0 or step == nsteps - 1):
            # joints sit exactly on the gait at the step's end (the Euler step writes them
            # at the start of the next step anyway)
            gait_eval(t, g, cr, ci, n - 3, qref, qdref, qddref)
            tref[0] = t
            for j in range(3, n):
                x[j] = qref[j]
                x[n + j] = qdref[j]
        bad = False
        for i in range(2 * n):
            if not (abs(x[i]) <= max_abs):
                bad = True
        if bad:
            return step
    return -1


@njit(cache=True, error_model="numpy")
def derivative(
    t,
    x,
    mode,
    free,
    g,
    cr,
    ci,
    servo,
    bodies,
    segs,
    sc,
    ext_body,
    ext_loc,
    ext_force,
    smodel,
    sparams,
    sstate,
):
    """One state derivative (for the adaptive integrator and the tests)."""
    n = x.shape[0] // 2
    work = (
        np.zeros((n, n)),
        np.zeros(n),
        np.zeros((n - 1, 2)),
        np.zeros((n - 1, 2)),
        np.zeros((n - 1, 2)),
        np.zeros((n - 2, 4)),
        np.zeros(n - 2),
        np.zeros((n - 2, 6)),
        np.zeros((n, n)),
        np.zeros(n),
        np.zeros(n, dtype=np.int64),
        np.zeros((n, 4)),
    )
    xs = x.copy()
    dx = np.zeros(2 * n)
    out = np.zeros((4, n))
    qref = np.zeros(n)
    qdref = np.zeros(n)
    qddref = np.zeros(n)
    qdd = np.zeros(n)
    applied = np.zeros(n)
    tau = np.zeros(n)
    mdiag = np.zeros(n)
    tref = np.full(1, np.nan)
    _deriv(
        t,
        xs,
        dx,
        mode,
        free,
        g,
        cr,
        ci,
        servo,
        tau,
        bodies,
        segs,
        sc,
        ext_body,
        ext_loc,
        ext_force,
        work,
        qref,
        qdref,
        qddref,
        tref,
        qdd,
        applied,
        mdiag,
        0.0,
        True,
        smodel,
        sparams,
        sstate,
    )
    out[0] = qdd
    out[1] = applied
    out[2] = tau
    out[3, :] = 0.0
    return dx, out


@njit(cache=True, parallel=True)
def run_batch(
    X0,
    dt,
    nsteps,
    rec_every,
    mode,
    method,
    free,
    G,
    CR,
    CI,
    servo,
    bodies,
    segs,
    sc,
    max_abs,
    rec_t,
    rec_x,
    status,
    smodel,
    sparams,
    sstate0,
):
    """Run one simulation per gait ``X0[i], G[i], CR[i], CI[i]`` in parallel (prange)."""
    ng = G.shape[0]
    n = X0.shape[1] // 2
    eb = np.zeros(0, dtype=np.int64)
    el = np.zeros((0, 2))
    ef = np.zeros((0, 2))
    for i in prange(ng):
        x = X0[i].copy()
        nrec = rec_t.shape[1]
        rq = np.zeros((nrec, n))
        ra = np.zeros((nrec, n))
        rt = np.zeros((nrec, n))
        sst = sstate0.copy()
        status[i] = run(
            x,
            0,
            dt,
            nsteps,
            rec_every,
            0,
            mode,
            method,
            free,
            G[i],
            CR[i],
            CI[i],
            servo,
            bodies,
            segs,
            sc,
            eb,
            el,
            ef,
            max_abs,
            rec_t[i],
            rec_x[i],
            rq,
            ra,
            rt,
            smodel,
            sparams,
            sst,
        )
