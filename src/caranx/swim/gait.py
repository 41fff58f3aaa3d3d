"""Joint references for the swimmer: the gait's shape as a Fourier series in phase, and a
run-time command (frequency, amplitude scale, per-joint bias) that changes smoothly.

The joint angles follow ``theta(t) = a(t) Theta(phi(t)) + b(t)`` where ``Theta`` is one
period of the unbiased gait as a function of the phase ``phi`` (cycles), ``phi' = f(t)``, and
``f``, ``a`` and ``b`` relax exponentially with time constant ``ramp_s`` from their values at
the last command to the commanded ones:

    f(t) = f1 + (f0 - f1) e,   a(t) = a1 + (a0 - a1) e,   b(t) = b1 + (b0 - b1) e,
    e = exp(-(t - t0) / ramp_s),   phi(t) = phi0 + f1 (t - t0) + (f0 - f1) ramp_s (1 - e).

So the wave stays phase-continuous when f changes and the joint rates stay finite when the
amplitude or the bias jumps. With constant f, a = 1 and b the gait's bias this is exactly the
joint table played with its smooth Fourier interpolation (``joint_table(design).at(t)``).

Sources of ``Theta``: ``"table"`` (the gait's M x N table, as the firmware plays it) or
``"wave"`` (the chain fitted to the continuous wave at :data:`WAVE_POSTURES` postures per
period; the chord fit is smooth in t, so its Fourier series is the continuous-wave fit to
round-off).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from caranx import _validate as v
from caranx.design import Design
from caranx.swim._kernel_layout import G_A0, G_A1, G_F0, G_F1, G_HEAD, G_PH0, G_T0, G_TAU

__all__ = ["GAIT_SOURCES", "WAVE_POSTURES", "GaitCommand", "GaitRamp", "GaitShape", "gait_shape"]

GAIT_SOURCES = ("table", "wave")
#: Postures per period used to represent the continuous wave.
WAVE_POSTURES = 96


@dataclass(frozen=True)
class GaitShape:
    """One period of the unbiased gait as a Fourier series in phase (cycles).

    ``Theta(phi) = Re(sum_h (cr[h] + i ci[h]) exp(2 pi i h phi))``.

    Attributes
    ----------
    cr, ci : ndarray, shape (H, N), rad
    f_hz : float
        The design's tail-beat frequency.
    bias_rad : ndarray, shape (N,)
        The design's bias.
    source : str
    """

    cr: np.ndarray
    ci: np.ndarray
    f_hz: float
    bias_rad: np.ndarray
    source: str

    @property
    def n_links(self) -> int:
        """N."""
        return int(self.cr.shape[1])

    def evaluate(self, phase: np.ndarray) -> np.ndarray:
        """``Theta`` at phases (cycles), shape (n, N), rad."""
        ph = np.atleast_1d(np.asarray(phase, dtype=float))
        h = np.arange(self.cr.shape[0])
        e = np.exp(2j * math.pi * np.outer(ph, h))
        return np.real(e @ (self.cr + 1j * self.ci))


def gait_shape(design: Design, source: str = "table") -> GaitShape:
    """The gait shape of a design (see the module docstring)."""
    from caranx.reference import PeriodicReference
    from caranx.table import compute_joint_table

    v.choice("source", source, GAIT_SOURCES)
    g = design.gait
    M = g.M if source == "table" else WAVE_POSTURES
    table = compute_joint_table(g.wave, design.fish.link_lengths, M=M, method=g.method)
    ref = PeriodicReference(table.angles_rad, period_s=1.0, kind="fourier")
    ref(np.zeros(1))  # fills the coefficient cache
    coef = ref._cache["coef"]
    return GaitShape(
        cr=np.ascontiguousarray(coef.real),
        ci=np.ascontiguousarray(coef.imag),
        f_hz=g.wave.f,
        bias_rad=g.bias_for(design.fish.n_links),
        source=source,
    )


@dataclass(frozen=True)
class GaitCommand:
    """What the swimmer is told to do: tail-beat frequency, amplitude scale and joint bias.

    Attributes
    ----------
    f_hz : float
        Tail-beat frequency (Hz), > 0.
    amplitude : float
        Scale of the gait's joint angles (1 = the design's gait, 0 = tail still).
    bias_rad : tuple of float
        Per-joint bias (rad, + bends the tail right), one per joint.
    """

    f_hz: float
    amplitude: float = 1.0
    bias_rad: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        v.positive("f_hz", self.f_hz, "Hz")
        v.non_negative("amplitude", self.amplitude)
        object.__setattr__(self, "bias_rad", v.float_tuple("bias_rad", self.bias_rad, "rad"))


@dataclass
class GaitRamp:
    """Mutable ramp state of a running gait (lives in the simulator, not in parameters)."""

    n_links: int
    ramp_s: float
    t0: float = 0.0
    f0: float = 1.0
    f1: float = 1.0
    a0: float = 1.0
    a1: float = 1.0
    phase0: float = 0.0
    b0: np.ndarray = field(default_factory=lambda: np.zeros(0))
    b1: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def start(cls, shape: GaitShape, command: GaitCommand, ramp_s: float) -> GaitRamp:
        """A ramp already settled on ``command`` at t = 0, phase 0."""
        b = _bias(command, shape.n_links)
        return cls(shape.n_links, v.positive("ramp_s", ramp_s, "s"), 0.0, command.f_hz,
                   command.f_hz, command.amplitude, command.amplitude, 0.0, b.copy(), b.copy())

    def values(self, t: float) -> tuple[float, float, float, np.ndarray]:
        """``(f, phase, a, b)`` at time t."""
        e = math.exp(-(t - self.t0) / self.ramp_s)
        f = self.f1 + (self.f0 - self.f1) * e
        ph = self.phase0 + self.f1 * (t - self.t0) + (self.f0 - self.f1) * self.ramp_s * (1 - e)
        a = self.a1 + (self.a0 - self.a1) * e
        return f, ph, a, self.b1 + (self.b0 - self.b1) * e

    def retarget(self, t: float, command: GaitCommand) -> None:
        """From time t on, relax towards ``command`` (values stay continuous at t)."""
        f, ph, a, b = self.values(t)
        self.t0, self.f0, self.a0, self.phase0, self.b0 = t, f, a, ph, b
        self.f1, self.a1, self.b1 = command.f_hz, command.amplitude, _bias(command, self.n_links)

    def pack(self) -> np.ndarray:
        """The parameter vector the kernel reads."""
        g = np.zeros(G_HEAD + 2 * self.n_links)
        g[G_T0], g[G_TAU], g[G_F0], g[G_F1] = self.t0, self.ramp_s, self.f0, self.f1
        g[G_A0], g[G_A1], g[G_PH0] = self.a0, self.a1, self.phase0
        g[G_HEAD : G_HEAD + self.n_links] = self.b0
        g[G_HEAD + self.n_links :] = self.b1
        return g


def _bias(command: GaitCommand, n: int) -> np.ndarray:
    if not command.bias_rad:
        return np.zeros(n)
    if len(command.bias_rad) != n:
        raise v.ParameterError(
            f"bias_rad must give one bias per joint ({n}), got {len(command.bias_rad)}"
        )
    return np.array(command.bias_rad, dtype=float)
