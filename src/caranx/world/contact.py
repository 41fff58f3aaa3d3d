"""Physical contact of the fish's skin with the walls and the obstacles.

The skin is a set of points on both flanks of every rigid body (the head and the N links),
``samples_per_body`` along each at the body's half width (:func:`skin`). A skin point that
penetrates a wall or an obstacle (signed distance ``d < 0``) is pushed back along the surface's
outward normal ``n`` by a penalty force

    F = max(0, k (-d) - c v_n) n,     v_n = v . n,

a spring-damper that only pushes (``k`` = ``stiffness_n_m``, ``c`` = ``damping_ns_m``), plus a
Coulomb-limited wet friction ``-min(mu |F|, c_t |v_t|) sign(v_t)`` along the surface. The forces
become generalised forces ``Q = sum_i J_i^T F_i`` on the coordinates ``(x, y, psi, q_1..q_N)``
of the free swimmer (head CoM, heading, joint angles), with ``J_i`` the Jacobian of point i,
computed here from the chain (:func:`skin_kinematics`).

:class:`ContactMonitor` turns the contact state into collision events: an episode with a
surface begins when the first skin point touches it (time, place, body part, normal speed) and
ends when none does; the number of episodes is the collision count.

Examples
--------
>>> import numpy as np
>>> from caranx.presets import get_preset
>>> fish = get_preset("paper").fish
>>> sk = skin(fish)
>>> k = skin_kinematics(sk, np.array([1.0, 0.5, 0.0]), np.zeros(4), np.zeros(3 + 4))
>>> k.points.shape == (len(sk.body), 2), round(float(k.points[:, 0].max()), 3)
(True, 1.14)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from caranx import _validate as v
from caranx.body import body_profile
from caranx.design import FishDesign
from caranx.world.behaviours import Event

__all__ = [
    "ContactMonitor",
    "ContactParams",
    "Skin",
    "SkinKinematics",
    "contact_forces",
    "skin",
    "skin_kinematics",
]


@dataclass(frozen=True)
class ContactParams:
    """Penalty contact: per skin point stiffness (N/m), damping (N s/m) and friction."""

    stiffness_n_m: float = 400.0
    damping_ns_m: float = 6.0
    friction: float = 0.3
    friction_damping_ns_m: float = 2.0
    samples_per_body: int = 7

    def __post_init__(self) -> None:
        v.positive("contact.stiffness_n_m", self.stiffness_n_m, "N/m")
        v.non_negative("contact.damping_ns_m", self.damping_ns_m, "N s/m")
        v.non_negative("contact.friction", self.friction)
        v.non_negative("contact.friction_damping_ns_m", self.friction_damping_ns_m, "N s/m")
        v.integer("contact.samples_per_body", self.samples_per_body, minimum=2)


@dataclass(frozen=True)
class Skin:
    """Skin points in body coordinates.

    Attributes
    ----------
    body : ndarray, shape (P,), int
        0 = head, j = link j.
    along_m : ndarray, shape (P,), m
        Offset along the body's backward axis ``t_b`` from its reference point (the head's
        CoM for the head, joint j for link j).
    lateral_m : ndarray, shape (P,), m
        Offset along ``n_b`` (``t_b`` turned +90 deg).
    spans_m : ndarray, shape (N + 1,), m
        Reference point to the next joint: ``com_to_joint_m``, then the link lengths.
    """

    body: np.ndarray
    along_m: np.ndarray
    lateral_m: np.ndarray
    spans_m: np.ndarray

    @property
    def n_links(self) -> int:
        """N."""
        return len(self.spans_m) - 1

    def part(self, i: int) -> str:
        """Body part of skin point i: ``"head"`` or ``"link j"``."""
        b = int(self.body[i])
        return "head" if b == 0 else f"link {b}"


def skin(fish: FishDesign, params: ContactParams | None = None) -> Skin:
    """The skin points of a design (both flanks, ``samples_per_body`` per body, plus the nose
    and the tail tip)."""
    p = params or ContactParams()
    prof = body_profile(fish)
    head = fish.head
    body: list[int] = []
    along: list[float] = []
    lateral: list[float] = []
    for b, seg in enumerate(prof.segments):
        xi = np.linspace(0.0, seg.length_m, p.samples_per_body)
        half = 0.5 * seg.width_at(xi)
        a = xi - (head.length_m - head.com_to_joint_m) if b == 0 else xi
        for sign in (1.0, -1.0):
            keep = half > 1e-6
            body.extend([b] * int(keep.sum()))
            along.extend(a[keep])
            lateral.extend(sign * half[keep])
        if b == 0:  # the nose
            body.append(0)
            along.append(-(head.length_m - head.com_to_joint_m))
            lateral.append(0.0)
    body.append(fish.n_links)  # the tail tip
    along.append(fish.links[-1].length_m)
    lateral.append(0.0)
    spans = np.concatenate([[head.com_to_joint_m], fish.link_lengths])
    return Skin(np.array(body), np.array(along), np.array(lateral), spans)


@dataclass(frozen=True)
class SkinKinematics:
    """Skin points in the world at one instant: positions (P, 2), velocities (P, 2) and
    Jacobians (P, 2, 3 + N) with respect to ``(x, y, psi, q_1..q_N)``."""

    points: np.ndarray
    velocities: np.ndarray
    jacobians: np.ndarray


def skin_kinematics(sk: Skin, head_pose: Any, q: Any, qd_full: Any) -> SkinKinematics:
    """World positions, velocities and Jacobians of the skin points.

    Parameters
    ----------
    sk : Skin
    head_pose : array_like, shape (3,)
        Head CoM (m) and heading (rad).
    q : array_like, shape (N,)
        Joint angles (rad).
    qd_full : array_like, shape (3 + N,)
        Rates of ``(x, y, psi, q_1..q_N)`` (m/s, rad/s).
    """
    pose = np.asarray(head_pose, dtype=float)
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd_full, dtype=float)
    n = sk.n_links
    nc = 3 + n
    beta = pose[2] + np.pi + np.concatenate([[0.0], np.cumsum(q)])  # (N + 1,)
    E = np.zeros((n + 1, nc))
    E[:, 2] = 1.0
    for b in range(1, n + 1):
        E[b, 3 : 3 + b] = 1.0
    t = np.stack([np.cos(beta), np.sin(beta)], axis=1)
    nrm = np.stack([-t[:, 1], t[:, 0]], axis=1)
    # Reference points P_b and their Jacobians.
    P = np.zeros((n + 1, 2))
    PJ = np.zeros((n + 1, 2, nc))
    P[0] = pose[:2]
    PJ[0, 0, 0] = PJ[0, 1, 1] = 1.0
    for b in range(n):
        P[b + 1] = P[b] + sk.spans_m[b] * t[b]
        PJ[b + 1] = PJ[b] + sk.spans_m[b] * nrm[b][:, None] * E[b][None, :]
    bi = sk.body
    r = sk.along_m[:, None] * t[bi] + sk.lateral_m[:, None] * nrm[bi]
    dr = sk.along_m[:, None] * nrm[bi] - sk.lateral_m[:, None] * t[bi]  # d r / d beta
    points = P[bi] + r
    J = PJ[bi] + dr[:, :, None] * E[bi][:, None, :]
    vel = np.einsum("pjk,k->pj", J, qd)
    return SkinKinematics(points, vel, J)


def contact_forces(
    world: Any, kin: SkinKinematics, params: ContactParams
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Penalty forces on the skin points and their generalised forces.

    Returns
    -------
    Q : ndarray, shape (3 + N,)
        Generalised forces on ``(x, y, psi, q_1..q_N)`` (N, N m).
    forces : ndarray, shape (P, 2), N
        Force on each skin point.
    depth : ndarray, shape (P,), m
        Penetration (0 where not touching).
    surface : ndarray, shape (P,), int
        Nearest surface of each point (0 = walls, i + 1 = ``world.obstacles[i]``).
    clearance : ndarray, shape (P,), m
        Signed distance of each point to that surface (negative = penetrating).
    """
    shapes = world.shapes
    p = kin.points
    ds, ns = [], []
    for s in shapes:
        d, nn = s.signed_distance(p)
        ds.append(d)
        ns.append(nn)
    D = np.stack(ds, axis=1)
    k = np.argmin(D, axis=1)
    idx = np.arange(len(p))
    d = D[idx, k]
    normal = np.stack(ns, axis=1)[idx, k]
    depth = np.maximum(-d, 0.0)
    touching = depth > 0
    forces = np.zeros_like(p)
    if np.any(touching):
        vn = np.einsum("pj,pj->p", kin.velocities, normal)
        fn = np.maximum(params.stiffness_n_m * depth - params.damping_ns_m * vn, 0.0)
        fn = np.where(touching, fn, 0.0)
        tang = np.stack([-normal[:, 1], normal[:, 0]], axis=1)
        vt = np.einsum("pj,pj->p", kin.velocities, tang)
        ft = -np.sign(vt) * np.minimum(
            params.friction * fn, params.friction_damping_ns_m * np.abs(vt)
        )
        forces = fn[:, None] * normal + ft[:, None] * tang
    Q = np.einsum("pjk,pj->k", kin.jacobians, forces)
    return Q, forces, depth, k, d


class ContactMonitor:
    """Collision episodes from the contact state (mutable; one per run).

    An episode with a surface begins when a skin point first penetrates it and ends only when
    every skin point is at least ``separation_m`` away from it again, so a fish resting or
    sliding along a wall is one collision, not one per tail beat.
    """

    def __init__(self, world: Any, sk: Skin, *, separation_m: float = 0.005) -> None:
        self.world = world
        self.skin = sk
        self.separation_m = v.non_negative("separation_m", separation_m, "m")
        self._active: set[int] = set()
        self.count = 0
        self.max_depth_m = 0.0

    def update(
        self,
        t: float,
        kin: SkinKinematics,
        depth: np.ndarray,
        surface: np.ndarray,
        clearance: np.ndarray | None = None,
    ) -> list[Event]:
        """Events of this instant: ``collision`` when contact with a surface begins.

        ``clearance`` (P,), m, is each point's signed distance to its nearest surface; without
        it an episode ends as soon as nothing penetrates.
        """
        events = []
        touching = depth > 0
        now = {int(s) for s in surface[touching]}
        near = (
            now if clearance is None else {int(s) for s in surface[clearance < self.separation_m]}
        )
        for s in sorted(now - self._active):
            pts = np.flatnonzero(touching & (surface == s))
            i = int(pts[np.argmax(depth[pts])])
            nn = self.world.shapes[s].signed_distance(kin.points[i : i + 1])[1][0]
            vn = float(kin.velocities[i] @ nn)
            events.append(
                Event(
                    t,
                    "collision",
                    {
                        "surface": self.world.surface_name(s),
                        "x_m": round(float(kin.points[i, 0]), 4),
                        "y_m": round(float(kin.points[i, 1]), 4),
                        "part": self.skin.part(i),
                        "normal_speed_m_s": round(-vn, 4),
                    },
                )
            )
            self.count += 1
        if touching.any():
            self.max_depth_m = max(self.max_depth_m, float(depth.max()))
        self._active = now | (self._active & near)
        return events
