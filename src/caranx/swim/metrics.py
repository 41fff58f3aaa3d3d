"""What a builder reads off a swimming run: speed, Strouhal number, stride, recoil, turning,
torques, power, cost of transport, and the fluid forces over time and per link.

All averages are taken over the *analysis window*: the last whole tail-beat periods after
``settle_s`` (default: the second half of the run). Lateral excursions are measured in the
frame of the beat-averaged path: the head's centre of mass and heading averaged over one
period (a moving average) give the mean path and its normal; the tail tip's and the head's
offsets along that normal, peak to peak within each beat, averaged over the beats, are the
tail amplitude A and the head sway.

Definitions (the JSON keys of ``caranx swim``):

=====================  =========================================================  ==========
key                    definition                                                 unit
=====================  =========================================================  ==========
speed_mps              mean of the head CoM velocity along the heading            m/s
speed_bl_per_s         speed_mps / body length                                    BL/s
strouhal               f A / U                                                    -
stride_m               U / f (distance per beat)                                  m
tail_amplitude_pp_m    A, peak-to-peak tail-tip excursion about the mean path     m
head_sway_pp_m         peak-to-peak head CoM excursion about the mean path        m
head_yaw_pp_rad        peak-to-peak heading about its beat average                rad
yaw_rate_rad_s         mean dpsi/dt                                               rad/s
turning_radius_m       U / |yaw rate|; null when straight (radius > 100 BL)       m
mean_power_w           mean of sum_j tau_j qd_j (joint mechanical power)          W
cost_of_transport      mean_power_w / (total mass * U)                            J/(kg m)
peak_joint_torque_nm   per joint, max |tau_j|                                     N m
=====================  =========================================================  ==========
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from caranx import _validate as v

if TYPE_CHECKING:  # pragma: no cover
    from caranx.swim.result import SwimResult

__all__ = ["STRAIGHT_RADIUS_BL", "ForceSeries", "SwimMetrics", "force_series", "swim_metrics"]

#: A turning radius above this many body lengths counts as straight swimming (null).
STRAIGHT_RADIUS_BL = 100.0


@dataclass(frozen=True)
class SwimMetrics:
    """Run metrics (see the module docstring for each definition)."""

    speed_mps: float
    speed_bl_per_s: float
    strouhal: float | None
    stride_m: float
    tail_amplitude_pp_m: float
    head_sway_pp_m: float
    head_yaw_pp_rad: float
    yaw_rate_rad_s: float
    turning_radius_m: float | None
    mean_power_w: float
    cost_of_transport: float | None
    peak_joint_torque_nm: tuple[float, ...]
    rms_joint_torque_nm: tuple[float, ...]
    frequency_hz: float
    window_s: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON (None stays None)."""
        d = asdict(self)
        d["peak_joint_torque_nm"] = list(self.peak_joint_torque_nm)
        d["rms_joint_torque_nm"] = list(self.rms_joint_torque_nm)
        d["window_s"] = list(self.window_s)
        return d


def _moving_average(x: np.ndarray, k: int) -> np.ndarray:
    """Centred moving average over k samples (valid part only), along axis 0."""
    c = np.cumsum(np.concatenate([np.zeros((1,) + x.shape[1:]), x]), axis=0)
    return (c[k:] - c[:-k]) / k


def swim_metrics(result: SwimResult, *, settle_s: float | None = None) -> SwimMetrics:
    """Metrics of a run over its analysis window (see the module docstring)."""
    t = result.t
    f = result.design.gait.wave.f
    T = 1.0 / f
    dt = float(t[1] - t[0])
    k = max(1, round(T / dt))
    start = t[-1] / 2.0 if settle_s is None else v.non_negative("settle_s", settle_s, "s")
    n_beats = math.floor((t[-1] - start) / T + 1e-9)
    if n_beats < 1:
        raise v.ParameterError(
            f"the run must cover at least one tail-beat period ({T:g} s) after settle_s = "
            f"{start:g} s; it ends at {t[-1]:g} s"
        )
    t0 = t[-1] - n_beats * T
    sel = t >= t0 - 1e-9
    q, qd = result.q[sel], result.qd[sel]
    psi = q[:, 2]
    u_fwd = qd[:, 0] * np.cos(psi) + qd[:, 1] * np.sin(psi)
    U = float(np.mean(u_fwd[:-1]))
    yaw_rate = float((psi[-1] - psi[0]) / (t[sel][-1] - t[sel][0]))
    # beat-averaged path: moving averages over one period (on the whole record)
    pos = result.q[:, :2]
    head_avg = _moving_average(pos, k)
    psi_avg = _moving_average(result.q[:, 2:3], k)[:, 0]
    off = k // 2
    idx = np.arange(head_avg.shape[0]) + off
    keep = t[idx] >= t0 - 1e-9
    idx, head_avg, psi_avg = idx[keep], head_avg[keep], psi_avg[keep]
    normal = np.stack([-np.sin(psi_avg), np.cos(psi_avg)], axis=1)
    tip = result.points_world[idx, -1]
    tip_lat = np.sum((tip - head_avg) * normal, axis=1)
    head_lat = np.sum((pos[idx] - head_avg) * normal, axis=1)
    yaw = result.q[idx, 2] - psi_avg
    A = _pp_per_beat(tip_lat, k)
    sway = _pp_per_beat(head_lat, k)
    yaw_pp = _pp_per_beat(yaw, k)
    L = result.design.fish.body_length_m
    radius = abs(U / yaw_rate) if yaw_rate != 0.0 else math.inf
    power = float(np.mean(result.joint_power_w[sel][:-1]))
    mass = result.design.fish.total_mass_kg
    tau = result.joint_torque[sel]
    return SwimMetrics(
        speed_mps=U,
        speed_bl_per_s=U / L,
        strouhal=f * A / U if U > 0 else None,
        stride_m=U / f,
        tail_amplitude_pp_m=A,
        head_sway_pp_m=sway,
        head_yaw_pp_rad=yaw_pp,
        yaw_rate_rad_s=yaw_rate,
        turning_radius_m=None if radius > STRAIGHT_RADIUS_BL * L else radius,
        mean_power_w=power,
        cost_of_transport=power / (mass * U) if U > 0 else None,
        peak_joint_torque_nm=tuple(float(x) for x in np.max(np.abs(tau), axis=0)),
        rms_joint_torque_nm=tuple(float(x) for x in np.sqrt(np.mean(tau**2, axis=0))),
        frequency_hz=f,
        window_s=(float(t0), float(t[-1])),
    )


def _pp_per_beat(x: np.ndarray, k: int) -> float:
    nb = x.size // k
    if nb < 1:
        return float(np.ptp(x))
    return float(np.mean([np.ptp(x[i * k : (i + 1) * k + 1]) for i in range(nb)]))


@dataclass(frozen=True)
class ForceSeries:
    """Fluid forces over a run, from the reference equations at each recorded sample.

    Attributes
    ----------
    t : ndarray, shape (n_t,), s
    thrust_n : ndarray, shape (n_t,)
        Reactive force (added mass included) along the heading, N.
    drag_n : ndarray, shape (n_t,)
        Resistive (and lumped) force along the heading, N (negative when it resists).
    lateral_n : ndarray, shape (n_t,)
        Total fluid force along the head's left normal, N.
    link_reactive_n, link_resistive_n : ndarray, shape (n_t, N + 1, 2)
        Force on each body (head first) in the head frame (forward, left), N; joint forces
        are counted on the body aft of the joint, the trailing-edge force on the last link.
    """

    t: np.ndarray
    thrust_n: np.ndarray
    drag_n: np.ndarray
    lateral_n: np.ndarray
    link_reactive_n: np.ndarray
    link_resistive_n: np.ndarray


def force_series(result: SwimResult) -> ForceSeries:
    """Thrust, drag, lateral force and per-link forces of a run (see :class:`ForceSeries`)."""
    from caranx.swim.model import body_forces, kinematics
    from caranx.swim.params import swim_params

    o = result.options
    p = swim_params(
        result.design.fish, o.fluid, head_drag=o.head_drag, current_mps=o.current_mps, rho=o.rho
    )
    nt = result.t.size
    nb = result.n_links + 1
    react = np.zeros((nt, nb, 2))
    resist = np.zeros((nt, nb, 2))
    for i in range(nt):
        kin = kinematics(p, result.q[i], result.qd[i])
        bf = body_forces(p, kin, result.qdd[i])
        psi = result.q[i, 2]
        R = np.array([[math.cos(psi), math.sin(psi)], [-math.sin(psi), math.cos(psi)]])
        react[i] = bf.reactive_force @ R.T
        resist[i] = bf.resistive_force @ R.T
    tot = react.sum(axis=1) + resist.sum(axis=1)
    return ForceSeries(
        result.t, react.sum(axis=1)[:, 0], resist.sum(axis=1)[:, 0], tot[:, 1], react, resist
    )
