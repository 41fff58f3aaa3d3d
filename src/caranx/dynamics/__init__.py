"""Dynamic models of the fish. Every model follows the contract of :mod:`caranx.dynamics.base`."""

from caranx.dynamics.base import DynamicModel, StateLayout

__all__ = ["DynamicModel", "StateLayout"]
