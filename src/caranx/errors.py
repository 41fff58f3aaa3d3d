"""The exception tree of caranx.

Every error a user can cause is a :class:`ParameterError`, which is also a
:class:`ValueError`; every failure of a computation that was given valid input is
a :class:`SimulationError`, which is also a :class:`RuntimeError`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CaranxError", "DivergenceError", "ParameterError", "SimulationError"]


class CaranxError(Exception):
    """Base class of every error raised on purpose by caranx."""


class ParameterError(CaranxError, ValueError):
    """A parameter broke a rule.

    The message names the parameter, the rule and the value it got, e.g.
    ``"links[2].length_m must be > 0 m, got -0.02"``.
    """


class SimulationError(CaranxError, RuntimeError):
    """A computation could not be completed with valid input."""


class DivergenceError(SimulationError):
    """A simulation blew up.

    Parameters
    ----------
    message : str
        What diverged.
    t : float
        Simulated time (s) at which the divergence was detected.
    state : array_like
        The last state vector (finite or not) at time ``t``.
    """

    def __init__(self, message: str, *, t: float, state: object) -> None:
        self.t = float(t)
        self.state = np.asarray(state, dtype=float).copy()
        with np.printoptions(precision=4, threshold=20):
            super().__init__(f"{message} at t = {self.t:.6g} s (state = {self.state})")
