"""Index layout of the gait parameter vector read by the compiled kernel (no numba here).

``[t0, ramp_s, f0, f1, fd0, a0, a1, ad0, phase0, b0 (N), b1 (N), bd0 (N)]``: for each ramped
quantity its value and rate at ``t0`` and its target (see :mod:`caranx.swim.gait`).
"""

G_T0, G_TAU, G_F0, G_F1, G_FD0, G_A0, G_A1, G_AD0, G_PH0 = range(9)
G_HEAD = 9
