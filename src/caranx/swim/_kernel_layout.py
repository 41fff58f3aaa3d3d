"""Index layout of the gait parameter vector read by the compiled kernel (no numba here)."""

G_T0, G_TAU, G_F0, G_F1, G_A0, G_A1, G_PH0 = range(7)
G_HEAD = 7
