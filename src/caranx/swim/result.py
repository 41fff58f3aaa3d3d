"""The result of a swimming run: time-first arrays, names, and the inputs that produced it.

Examples
--------
>>> from caranx.presets import get_preset
>>> from caranx.swim import simulate_swim
>>> res = simulate_swim(get_preset("paper"), 1.0)
>>> res.q.shape[1], res.coordinate_names[:3]
(7, ('x', 'y', 'psi'))
"""

from __future__ import annotations

import dataclasses
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from caranx.design import Design

if TYPE_CHECKING:  # pragma: no cover
    from caranx.swim.metrics import SwimMetrics
    from caranx.swim.simulate import SwimOptions

__all__ = ["SwimResult"]


@dataclass(frozen=True)
class SwimResult:
    """A recorded swimming run.

    Attributes
    ----------
    t : ndarray, shape (n_t,), s
    q, qd, qdd : ndarray, shape (n_t, 3 + N)
        ``x, y`` (m), ``psi`` (rad) of the head's centre of mass, then the joint angles (rad);
        their rates and accelerations.
    joint_torque : ndarray, shape (n_t, N), N m
        Torque each joint applies (prescribed: what the servos must deliver to follow the gait
        exactly; actuated: the servo torque).
    head_applied : ndarray, shape (n_t, 3)
        Generalised force that held head coordinates needed (N, N, N m; zero when free).
    design : Design
    options : SwimOptions
    fluid_name : str
    """

    _ARRAYS = ("t", "q", "qd", "qdd", "joint_torque", "head_applied")

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    joint_torque: np.ndarray
    head_applied: np.ndarray
    design: Design
    options: SwimOptions
    fluid_name: str
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_links(self) -> int:
        """N."""
        return int(self.q.shape[1] - 3)

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """``("x", "y", "psi", "q1", ..., "qN")``."""
        return ("x", "y", "psi", *tuple(f"q{j}" for j in range(1, self.n_links + 1)))

    @property
    def points_world(self) -> np.ndarray:
        """Nose, joints and tail tip over time, shape (n_t, N + 2, 2), m."""
        if "points" not in self._cache:
            from caranx.body import body_points_world

            self._cache["points"] = body_points_world(
                self.design.fish, self.q[:, :3], self.q[:, 3:]
            )
        return self._cache["points"]

    @property
    def joint_power_w(self) -> np.ndarray:
        """Mechanical power delivered by the joints, ``sum_j tau_j qd_j``, shape (n_t,), W."""
        return np.sum(self.joint_torque * self.qd[:, 3:], axis=1)

    def window(self, start_s: float, end_s: float | None = None) -> SwimResult:
        """The samples with ``start_s <= t <= end_s`` as a new result (same inputs)."""
        end = self.t[-1] if end_s is None else end_s
        sel = (self.t >= start_s - 1e-12) & (self.t <= end + 1e-12)
        if not np.any(sel):
            from caranx.errors import ParameterError

            raise ParameterError(
                f"window [{start_s:g}, {end:g}] s holds no sample of the run "
                f"[{self.t[0]:g}, {self.t[-1]:g}] s"
            )
        return SwimResult(
            self.t[sel],
            self.q[sel],
            self.qd[sel],
            self.qdd[sel],
            self.joint_torque[sel],
            self.head_applied[sel],
            self.design,
            self.options,
            self.fluid_name,
        )

    def to_motion(self, *, with_forces: bool = True, label: str | None = None) -> Any:
        """A :class:`caranx.viz.animate.SwimMotion` of the run, with the fluid force on each
        link (reactive + resistive, world frame) when ``with_forces``."""
        from caranx.viz.animate import SwimMotion

        forces = None
        if with_forces:
            from caranx.swim.metrics import force_series

            fs = force_series(self)
            total = (fs.link_reactive_n + fs.link_resistive_n)[:, 1:]  # links only, head frame
            c, s_ = np.cos(self.q[:, 2])[:, None], np.sin(self.q[:, 2])[:, None]
            forces = np.stack(
                [c * total[..., 0] - s_ * total[..., 1], s_ * total[..., 0] + c * total[..., 1]],
                axis=-1,
            )
        return SwimMotion(
            self.t,
            self.q[:, :3],
            self.q[:, 3:],
            forces,
            label or f"free swimming ({self.fluid_name}, {self.options.mode})",
        )

    def metrics(self, **kwargs: Any) -> SwimMetrics:
        """Run metrics (see :func:`caranx.swim.metrics.swim_metrics`)."""
        from caranx.swim.metrics import swim_metrics

        key = "metrics" + json.dumps(kwargs, sort_keys=True)
        if key not in self._cache:
            self._cache[key] = swim_metrics(self, **kwargs)
        return self._cache[key]

    # -- tables and files ----------------------------------------------------------------
    def columns(self) -> dict[str, np.ndarray]:
        """Named time series: t, coordinates, rates, joint torques, joint power, tail tip."""
        cols: dict[str, np.ndarray] = {"t_s": self.t}
        units = ["m", "m", "rad"] + ["rad"] * self.n_links
        for name, unit, i in zip(self.coordinate_names, units, range(self.q.shape[1]), strict=True):
            cols[f"{name}_{unit}"] = self.q[:, i]
        for name, unit, i in zip(self.coordinate_names, units, range(self.q.shape[1]), strict=True):
            cols[f"{name}_dot_{unit}_s"] = self.qd[:, i]
        for j in range(self.n_links):
            cols[f"tau{j + 1}_nm"] = self.joint_torque[:, j]
        cols["joint_power_w"] = self.joint_power_w
        tip = self.points_world[:, -1]
        cols["tip_x_m"], cols["tip_y_m"] = tip[:, 0], tip[:, 1]
        return cols

    def to_csv(self, path: str | Path | None = None) -> str:
        """The :meth:`columns` as CSV text; written atomically when ``path`` is given."""
        cols = self.columns()
        buf = io.StringIO()
        buf.write(",".join(cols) + "\n")
        np.savetxt(buf, np.column_stack(list(cols.values())), delimiter=",", fmt="%.10g")
        text = buf.getvalue()
        if path is not None:
            from caranx._io import atomic_write_text

            atomic_write_text(path, text)
        return text

    def save(self, path: str | Path) -> Path:
        """Save to a ``.npz`` file (arrays, the design as TOML-able dict, the options)."""
        from caranx._io import save_npz
        from caranx.design import design_to_dict

        opts = dataclasses.asdict(self.options)
        if not isinstance(opts["fluid"], str):
            opts["fluid"] = self.fluid_name
        meta = {
            "design": design_to_dict(self.design),
            "options": opts,
            "fluid_name": self.fluid_name,
        }
        return save_npz(path, {k: getattr(self, k) for k in self._ARRAYS}, meta)

    @classmethod
    def load(cls, path: str | Path) -> SwimResult:
        """Read a result written by :meth:`save`."""
        from caranx._io import load_npz
        from caranx.design import design_from_dict
        from caranx.swim.simulate import SwimOptions

        arrays, meta = load_npz(path, cls._ARRAYS, what="a swim result")
        opts = meta["options"]
        for k in ("current_mps", "hold"):
            opts[k] = tuple(opts[k])
        return cls(
            **arrays,
            design=design_from_dict(meta["design"]),
            options=SwimOptions(**opts),
            fluid_name=meta["fluid_name"],
        )
