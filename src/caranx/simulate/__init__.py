"""Time integration of the dynamic models."""

from caranx.simulate.integrators import INTEGRATORS, integrate_adaptive, integrate_fixed, rk4_step

__all__ = ["INTEGRATORS", "integrate_adaptive", "integrate_fixed", "rk4_step"]
