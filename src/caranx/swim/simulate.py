"""Running the free swimmer: one-shot runs (:func:`simulate_swim`), a stepping simulator for
the pool (:class:`SwimSimulator`) and batches of gaits (:func:`simulate_batch`).

Stepping API (for the pool and anything that drives a fish at run time)
----------------------------------------------------------------------
>>> from caranx.presets import get_preset
>>> from caranx.swim import SwimSimulator
>>> sim = SwimSimulator(get_preset("paper"), dt=1e-3)
>>> st = sim.advance(0.5)                    # simulate 0.5 s (any multiple of dt)
>>> cmd = sim.command(f_hz=1.5, bias_rad=(0.1, 0.1, 0.1, 0.1))  # smooth change from now
>>> sim.set_external_forces([(0, (0.0, 0.0), (0.0, 0.1))])  # body 0, world point, force
>>> st = sim.advance(0.5)
>>> st = sim.state                           # SwimState: t, pose, velocity, points_world
>>> st.points_world.shape                    # nose, joints 1..N, tail tip
(6, 2)
>>> result = sim.result()                    # SwimResult of everything recorded so far

* :meth:`SwimSimulator.command` (``f_hz``, ``amplitude``, ``bias_rad``, ``stop``) retargets the
  gait; f, amplitude and bias relax with time constant ``ramp_s`` and the wave phase is
  continuous (:mod:`caranx.swim.gait`), so joint angles and rates stay continuous.
  ``stop=True`` commands amplitude 0 (the bias is kept unless given).
* :meth:`SwimSimulator.set_external_forces` takes ``(body, world_point, world_force)``
  triples (body 0 = head, j = link j; N); they act from the next :meth:`advance` on, fixed to
  the material point that was at ``world_point``, until replaced (``[]`` clears them).
* :attr:`SwimSimulator.state` exposes the head pose ``(x, y, psi)``, its velocity, the joint
  angles and rates, and the world positions of nose, joints and tail tip.
* :meth:`SwimSimulator.advance` raises :class:`~caranx.errors.DivergenceError` with the time
  and the state if the run blows up; it never leaves NaN in the state.

Modes: ``"prescribed"`` (joints follow the gait exactly; the head's 3 coordinates are
integrated; joint torques come out) and ``"actuated"`` (each joint is driven by its servo and
all 3 + N coordinates are integrated). Servo models in actuated mode (``servo``):
``"hobby"`` (default) is issue 3's hobby servo (:mod:`caranx.control.servo`: the gait angle
sent as a pulse at the servo's frame rate, quantised and latched, its own position loop with
dead band, and the DC motor's stall torque and back-EMF speed limit), ticked once per step;
``"pd"`` is a continuous PD loop (``servo_kp``, ``servo_kd``) on the gait reference with the
same torque-speed envelope and angle range; ``"pid"`` is issue 3's discrete PID per joint
(:mod:`caranx.control.pid`, the paper's joint controller) sampled every step, its torque
clipped to the stall torque and the motor's torque-speed envelope.

Fixed-step integrators (``method``): ``"euler"`` (semi-implicit, one evaluation per step; the
default for controller-in-the-loop runs), ``"heun"`` (RK2) and ``"rk4"``; ``"adaptive"`` runs
SciPy's DOP853 on the same right-hand side (reference runs).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from caranx import _validate as v
from caranx.design import Design
from caranx.errors import DivergenceError
from caranx.swim.fluid import DEFAULT_FLUID, FluidModel
from caranx.swim.gait import GaitCommand, GaitRamp, GaitShape, gait_shape
from caranx.swim.params import SwimParams, swim_params
from caranx.swim.result import SwimResult

__all__ = [
    "METHODS",
    "MODES",
    "BatchResult",
    "SwimOptions",
    "SwimSimulator",
    "SwimState",
    "simulate_batch",
    "simulate_swim",
]

MODES = ("prescribed", "actuated")
SERVO_MODELS = ("hobby", "pd", "pid")
METHODS = {"euler": 0, "heun": 1, "rk4": 2}
HEAD_COORDS = ("x", "y", "psi")


@dataclass(frozen=True)
class SwimOptions:
    """How to simulate (all keyword options of :func:`simulate_swim`).

    Attributes
    ----------
    mode : {"prescribed", "actuated"}
    fluid : str or FluidModel
        Fluid model name (see :mod:`caranx.swim.fluid`), default ``"lighthill"``.
    head_drag : bool
        Add the paper's lumped drag on the head.
    current_mps : (float, float)
        Uniform water current (m/s, world).
    dt : float
        Fixed step (s); for ``"adaptive"`` the output spacing.
    method : {"euler", "heun", "rk4", "adaptive"}
    record_dt : float
        Spacing of the recorded samples (s), a multiple of dt.
    source : {"table", "wave"}
        The gait's joint table (smoothly interpolated) or the continuous wave.
    ramp_s : float
        Time constant of command changes (s).
    hold : tuple of str
        Head coordinates held at their initial velocity (``"x"``, ``"y"``, ``"psi"``): e.g.
        ``("y", "psi")`` holds sway and yaw; ``("x", "y", "psi")`` tows the fish.
    servo : {"hobby", "pd", "pid"}
        Servo model in actuated mode (see the module docstring).
    servo_kp, servo_kd : float
        Gains of the ``"pd"`` servo (N m/rad, N m s/rad).
    pid_kp, pid_ki, pid_kd, pid_tf : float
        Gains of the ``"pid"`` joint controller (N m/rad, N m/(rad s), N m s/rad) and its
        derivative filter time constant (s); sampled every step dt.
    rho : float or None
        Water density override (kg/m^3).
    max_abs : float
        A state entry beyond this is a divergence.
    rtol, atol : float
        Tolerances of the adaptive method.
    """

    mode: str = "prescribed"
    fluid: str | FluidModel = DEFAULT_FLUID
    head_drag: bool = False
    current_mps: tuple[float, float] = (0.0, 0.0)
    dt: float = 1e-3
    method: str = "euler"
    record_dt: float = 0.01
    source: str = "table"
    ramp_s: float = 0.5
    hold: tuple[str, ...] = ()
    servo: str = "hobby"
    servo_kp: float = 8.0
    servo_kd: float = 0.08
    pid_kp: float = 4.0
    pid_ki: float = 2.0
    pid_kd: float = 0.02
    pid_tf: float = 0.005
    rho: float | None = None
    max_abs: float = 1e6
    rtol: float = 1e-9
    atol: float = 1e-11

    def __post_init__(self) -> None:
        v.choice("mode", self.mode, MODES)
        v.choice("method", self.method, (*METHODS, "adaptive"))
        v.positive("dt", self.dt, "s")
        v.positive("record_dt", self.record_dt, "s")
        ratio = self.record_dt / self.dt
        if self.method != "adaptive" and abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise v.ParameterError(
                f"record_dt must be a whole multiple of dt = {self.dt:g} s, got {self.record_dt:g}"
            )
        v.choice("source", self.source, ("table", "wave"))
        v.positive("ramp_s", self.ramp_s, "s")
        for h in self.hold:
            v.choice("hold", h, HEAD_COORDS)
        object.__setattr__(self, "hold", tuple(self.hold))
        v.choice("servo", self.servo, SERVO_MODELS)
        if self.method == "adaptive" and self.mode == "actuated" and self.servo != "pd":
            raise v.ParameterError(
                f"method 'adaptive' cannot run the {self.servo} servo (a sampled controller); "
                "use servo='pd' or a fixed-step method"
            )
        v.positive("servo_kp", self.servo_kp, "N m/rad")
        v.non_negative("servo_kd", self.servo_kd, "N m s/rad")
        v.positive("max_abs", self.max_abs)

    @property
    def record_every(self) -> int:
        """Steps between records."""
        return max(1, round(self.record_dt / self.dt))


@dataclass(frozen=True)
class SwimState:
    """The swimmer at one instant.

    Attributes
    ----------
    t : float, s
    pose : ndarray, shape (3,)
        Head centre of mass (x, y) (m) and heading psi (rad).
    velocity : ndarray, shape (3,)
        (xdot, ydot, psidot) (m/s, rad/s).
    q, qd : ndarray, shape (N,)
        Joint angles (rad) and rates (rad/s).
    points_world : ndarray, shape (N + 2, 2), m
        Nose, joints 1..N and tail tip.
    """

    t: float
    pose: np.ndarray
    velocity: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    points_world: np.ndarray

    @property
    def speed_mps(self) -> float:
        """Speed of the head's centre of mass (m/s)."""
        return float(np.hypot(*self.velocity[:2]))


def _servo_table(design: Design, opts: SwimOptions) -> np.ndarray:
    rows = []
    for s in design.fish.servos:
        rows.append(
            (
                opts.servo_kp,
                opts.servo_kd,
                s.torque_limit_nm,
                s.angle_min_rad,
                s.angle_max_rad,
                s.speed_limit_rad_s,
            )
        )
    return np.array(rows, dtype=float)


def _hobby_servo(design: Design, opts: SwimOptions) -> tuple[int, np.ndarray, np.ndarray]:
    """Kernel arrays of issue 3's servo model and PID: parameters (N, 20) and memory (N, 9)."""
    from caranx.control.pid import pid_gains_array, pid_new_state
    from caranx.control.servo import servo_new_state, servo_params_array

    smodel = {"pd": 0, "hobby": 1, "pid": 2}[opts.servo] if opts.mode == "actuated" else 0
    n = design.fish.n_links
    ts = np.array([s.torque_limit_nm for s in design.fish.servos])
    gains = pid_gains_array(opts.pid_kp, opts.pid_ki, opts.pid_kd, opts.pid_tf, -ts, ts, n_joints=n)
    params = np.ascontiguousarray(np.hstack([servo_params_array(design.fish.servos), gains]))
    state = np.ascontiguousarray(
        np.hstack([servo_new_state(n), pid_new_state(n), np.zeros((n, 1))])
    )
    return smodel, params, state


def _free_mask(n_links: int, opts: SwimOptions) -> np.ndarray:
    free = np.ones(3 + n_links, dtype=np.bool_)
    for h in opts.hold:
        free[HEAD_COORDS.index(h)] = False
    if opts.mode == "prescribed":
        free[3:] = False
    return free


class SwimSimulator:
    """A fish that can be advanced in chunks, commanded and pushed (see the module docstring).

    Parameters
    ----------
    design : Design
    options : SwimOptions, optional
    x0 : array_like, shape (2 (3 + N),), optional
        Initial state ``[x, y, psi, q_1..q_N, rates]``; default at rest at the origin heading
        +x, with the joints on the gait at t = 0.
    **kwargs
        Fields of :class:`SwimOptions` (instead of ``options``).
    """

    def __init__(
        self,
        design: Design,
        options: SwimOptions | None = None,
        *,
        x0: Any = None,
        **kwargs: Any,
    ) -> None:
        from caranx.swim import _kernel as K

        self._K = K
        opts = options if options is not None else SwimOptions()
        if kwargs:
            opts = replace(opts, **kwargs)
        if opts.method == "adaptive":
            raise v.ParameterError(
                "method must be a fixed-step method (euler, heun, rk4) for the stepping "
                "simulator, got 'adaptive'"
            )
        self.design = design
        self.options = opts
        self.params: SwimParams = swim_params(
            design.fish,
            opts.fluid,
            head_drag=opts.head_drag,
            current_mps=opts.current_mps,
            rho=opts.rho,
        )
        self.shape: GaitShape = gait_shape(design, opts.source)
        self._command = GaitCommand(self.shape.f_hz, 1.0, tuple(self.shape.bias_rad))
        self._ramp = GaitRamp.start(self.shape, self._command, opts.ramp_s)
        self._servo = _servo_table(design, opts)
        self._smodel, self._sparams, self._sstate = _hobby_servo(design, opts)
        self._free = _free_mask(design.fish.n_links, opts)
        n = self.params.n_dof
        self._t = 0.0
        self._step = 0
        self._x = _initial_state(self, x0)
        self._ext = (np.zeros(0, dtype=np.int64), np.zeros((0, 2)), np.zeros((0, 2)))
        self._chunks: list[tuple[np.ndarray, ...]] = []
        self._n = n

    # -- commands ------------------------------------------------------------------------
    def command(
        self,
        *,
        f_hz: float | None = None,
        amplitude: float | None = None,
        bias_rad: Any = None,
        stop: bool = False,
    ) -> GaitCommand:
        """Retarget the gait from now on; ``None`` keeps a value. Returns the new command."""
        c = self._command
        new = GaitCommand(
            c.f_hz if f_hz is None else f_hz,
            0.0 if stop else (c.amplitude if amplitude is None else amplitude),
            c.bias_rad
            if bias_rad is None
            else tuple(
                np.broadcast_to(np.asarray(bias_rad, dtype=float), (self.design.fish.n_links,))
            ),
        )
        self._ramp.retarget(self._t, new)
        self._command = new
        return new

    def set_external_forces(self, forces: Any) -> None:
        """External point forces ``[(body, world_point (2,), world_force (2,)), ...]`` (N)."""
        kin = _body_frames(self)
        bodies, locs, fs = [], [], []
        for i, item in enumerate(forces):
            try:
                body, point, force = item
            except (TypeError, ValueError):
                raise v.ParameterError(
                    f"forces[{i}] must be (body, world_point, world_force), got {item!r}"
                ) from None
            b = v.integer(f"forces[{i}].body", body, minimum=0)
            if b > self.design.fish.n_links:
                raise v.ParameterError(
                    f"forces[{i}].body must be <= N = {self.design.fish.n_links}, got {b}"
                )
            pt = np.asarray(v.float_tuple(f"forces[{i}].point", point, "m"))
            f = np.asarray(v.float_tuple(f"forces[{i}].force", force, "N"))
            if pt.shape != (2,) or f.shape != (2,):
                raise v.ParameterError(f"forces[{i}]: point and force must be 2-vectors")
            com, tvec, nvec = kin[b]
            r = pt - com
            bodies.append(b)
            locs.append((r @ tvec, r @ nvec))
            fs.append(f)
        self._ext = (
            np.array(bodies, dtype=np.int64),
            np.array(locs, dtype=float).reshape(-1, 2),
            np.array(fs, dtype=float).reshape(-1, 2),
        )

    # -- stepping ------------------------------------------------------------------------
    def advance(self, duration: float) -> SwimState:
        """Simulate ``duration`` seconds (a whole number of steps dt) and return the state."""
        opts = self.options
        v.positive("duration", duration, "s")
        nsteps = round(duration / opts.dt)
        if nsteps < 1 or abs(nsteps * opts.dt - duration) > 1e-9 * max(1.0, duration):
            raise v.ParameterError(
                f"duration must be a positive whole number of steps dt = {opts.dt:g} s, "
                f"got {duration:g} s"
            )
        every = opts.record_every
        step0 = self._step
        skip = 1 if self._chunks else 0
        first = step0 + skip
        last = step0 + nsteps
        nrec = last // every - (first - 1) // every if last >= first else 0
        n = self._n
        rec_t = np.zeros(nrec)
        rec_x = np.zeros((nrec, 2 * n))
        rec_qdd = np.zeros((nrec, n))
        rec_app = np.zeros((nrec, n))
        rec_tau = np.zeros((nrec, n))
        x = self._x.copy()
        sstate = self._sstate.copy()
        status = self._K.run(
            x,
            step0,
            opts.dt,
            nsteps,
            every,
            skip,
            0 if opts.mode == "prescribed" else 1,
            METHODS[opts.method],
            self._free,
            self._ramp.pack(),
            self.shape.cr,
            self.shape.ci,
            self._servo,
            self.params.bodies,
            self.params.segments,
            self.params.scalars,
            *self._ext,
            opts.max_abs,
            rec_t,
            rec_x,
            rec_qdd,
            rec_app,
            rec_tau,
            self._smodel,
            self._sparams,
            sstate,
        )
        if status >= 0:
            t_bad = self._t + (status + 1) * opts.dt
            raise DivergenceError("free swimmer diverged", t=t_bad, state=x)
        self._chunks.append((rec_t, rec_x, rec_qdd, rec_app, rec_tau))
        self._sstate = sstate
        self._step += nsteps
        self._t = self._step * opts.dt
        self._x = x
        return self.state

    # -- state ---------------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Simulated time (s)."""
        return self._t

    @property
    def state(self) -> SwimState:
        """The current :class:`SwimState`."""
        from caranx.body import body_points_world

        n = self._n
        x = self._x
        pts = body_points_world(self.design.fish, x[:3], x[3:n])
        return SwimState(
            self._t, x[:3].copy(), x[n : n + 3].copy(), x[3:n].copy(), x[n + 3 :].copy(), pts
        )

    @property
    def x(self) -> np.ndarray:
        """The full state vector ``[q, qd]`` (a copy)."""
        return self._x.copy()

    def result(self) -> SwimResult:
        """Everything recorded so far as a :class:`SwimResult`."""
        if not self._chunks:
            raise v.ParameterError("the simulator has not been advanced yet; call advance() first")
        parts = list(zip(*self._chunks, strict=True))
        t, x, qdd, app, tau = (np.concatenate(p) for p in parts)
        return _make_result(self, t, x, qdd, app, tau)


def _body_frames(sim: SwimSimulator) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    from caranx.swim.model import kinematics

    n = sim._n
    kin = kinematics(sim.params, sim._x[:n], sim._x[n:])
    return [(kin.com[b], kin.t[b], kin.n[b]) for b in range(sim.design.fish.n_links + 1)]


def _initial_state(sim: SwimSimulator, x0: Any) -> np.ndarray:
    n = sim.params.n_dof
    if x0 is not None:
        x = np.array(v.float_tuple("x0", list(np.ravel(x0))), dtype=float)
        if x.shape != (2 * n,):
            raise v.ParameterError(f"x0 must have 2 (3 + N) = {2 * n} entries, got {x.size}")
        return x.copy()
    x = np.zeros(2 * n)
    q, qd, _ = _gait_reference(sim, 0.0)
    x[3:n] = q
    x[n + 3 :] = qd
    return x


def _gait_reference(sim: SwimSimulator, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = sim.params.n_dof
    q, qd, qdd = np.zeros(n), np.zeros(n), np.zeros(n)
    sim._K.gait_eval(t, sim._ramp.pack(), sim.shape.cr, sim.shape.ci, n - 3, q, qd, qdd)
    return q[3:], qd[3:], qdd[3:]


def _make_result(sim: SwimSimulator, t, x, qdd, app, tau) -> SwimResult:
    n = sim.params.n_dof
    opts = sim.options
    joint_tau = app[:, 3:] if opts.mode == "prescribed" else tau[:, 3:]
    return SwimResult(
        t=t,
        q=x[:, :n],
        qd=x[:, n:],
        qdd=qdd,
        joint_torque=joint_tau,
        head_applied=app[:, :3],
        design=sim.design,
        options=opts,
        fluid_name=sim.params.fluid.name,
    )


def simulate_swim(
    design: Design,
    duration: float,
    options: SwimOptions | None = None,
    *,
    x0: Any = None,
    initial_velocity: Any = None,
    **kwargs: Any,
) -> SwimResult:
    """Simulate the design swimming freely for ``duration`` seconds.

    Parameters
    ----------
    design : Design
    duration : float, s
    options : SwimOptions, optional
        Or give its fields as keywords (``mode=``, ``fluid=``, ``dt=``, ``method=``, ...).
    x0 : array_like, shape (2 (3 + N),), optional
        Initial state; default at rest at the origin with the joints on the gait.
    initial_velocity : (float, float, float), optional
        Initial head velocity (xdot, ydot, psidot); with ``hold`` it is the towing velocity.

    Returns
    -------
    SwimResult
    """
    opts = options if options is not None else SwimOptions()
    if kwargs:
        opts = replace(opts, **kwargs)
    v.positive("duration", duration, "s")
    if opts.method != "adaptive":
        sim = SwimSimulator(design, opts, x0=x0)
        if initial_velocity is not None:
            sim._x[sim._n : sim._n + 3] = _vec3(initial_velocity)
        sim.advance(duration)
        return sim.result()
    return _simulate_adaptive(design, duration, opts, x0, initial_velocity)


def _vec3(val: Any) -> np.ndarray:
    a = np.asarray(v.float_tuple("initial_velocity", val), dtype=float)
    if a.shape != (3,):
        raise v.ParameterError(f"initial_velocity must be (xdot, ydot, psidot), got {val!r}")
    return a


def _simulate_adaptive(design, duration, opts, x0, initial_velocity) -> SwimResult:
    from caranx.simulate.integrators import integrate_adaptive
    from caranx.swim import _kernel as K

    fixed = replace(opts, method="rk4")
    sim = SwimSimulator(design, fixed, x0=x0)
    if initial_velocity is not None:
        sim._x[sim._n : sim._n + 3] = _vec3(initial_velocity)
    mode = 0 if opts.mode == "prescribed" else 1
    g = sim._ramp.pack()
    noe = (np.zeros(0, dtype=np.int64), np.zeros((0, 2)), np.zeros((0, 2)))

    def deriv(t: float, x: np.ndarray) -> tuple[np.ndarray, Any]:
        return K.derivative(
            t,
            x,
            mode,
            sim._free,
            g,
            sim.shape.cr,
            sim.shape.ci,
            sim._servo,
            sim.params.bodies,
            sim.params.segments,
            sim.params.scalars,
            *noe,
            0,
            sim._sparams,
            sim._sstate,
        )

    def f(t: float, x: np.ndarray) -> np.ndarray:
        return deriv(t, x)[0]

    n_out = round(duration / opts.record_dt)
    t_eval = np.linspace(0.0, n_out * opts.record_dt, n_out + 1)
    t, x = integrate_adaptive(
        f, sim._x, t_eval, rtol=opts.rtol, atol=opts.atol, max_abs=opts.max_abs
    )
    n = sim._n
    qdd = np.zeros((t.size, n))
    app = np.zeros((t.size, n))
    tau = np.zeros((t.size, n))
    for i in range(t.size):
        _dx, out = deriv(t[i], x[i])
        if mode == 0:
            q, qd, _ = _gait_reference(sim, float(t[i]))
            x[i, 3:n] = q
            x[i, n + 3 :] = qd
        qdd[i], app[i], tau[i] = out[0], out[1], out[2]
    sim.options = opts
    return _make_result(sim, t, x, qdd, app, tau)


@dataclass(frozen=True)
class BatchResult:
    """Head trajectories of a batch of gaits.

    Attributes
    ----------
    t : ndarray, shape (n_t,), s
    head : ndarray, shape (n_gaits, n_t, 6)
        ``x, y, psi, xdot, ydot, psidot`` of each run.
    status : ndarray, shape (n_gaits,)
        -1 finished; otherwise the step after which the run diverged.
    """

    t: np.ndarray
    head: np.ndarray
    status: np.ndarray

    def mean_speed_mps(self, settle_s: float) -> np.ndarray:
        """Mean speed of the head along its heading after ``settle_s`` (m/s)."""
        sel = self.t >= settle_s
        h = self.head[:, sel]
        return np.mean(h[..., 3] * np.cos(h[..., 2]) + h[..., 4] * np.sin(h[..., 2]), axis=1)


def simulate_batch(
    designs: list[Design],
    duration: float,
    options: SwimOptions | None = None,
    **kwargs: Any,
) -> BatchResult:
    """Simulate many gaits of the same fish in parallel (numba ``prange``, all cores).

    All designs must share the fish (the body); their gaits (wave, M, fit, bias) may differ.
    """
    from caranx.swim import _kernel as K

    opts = options if options is not None else SwimOptions()
    if kwargs:
        opts = replace(opts, **kwargs)
    if not designs:
        raise v.ParameterError("designs must hold at least one design, got none")
    fish = designs[0].fish
    for i, d in enumerate(designs):
        if d.fish != fish:
            raise v.ParameterError(f"designs[{i}] has a different fish; a batch shares the body")
    proto = SwimSimulator(designs[0], opts)
    shapes = [proto.shape] + [gait_shape(d, opts.source) for d in designs[1:]]
    ramps = [
        GaitRamp.start(sh, GaitCommand(sh.f_hz, 1.0, tuple(sh.bias_rad)), opts.ramp_s)
        for sh in shapes
    ]
    H = max(sh.cr.shape[0] for sh in shapes)
    N = fish.n_links
    n = proto._n
    CR = np.zeros((len(shapes), H, N))
    CI = np.zeros((len(shapes), H, N))
    G = np.array([r.pack() for r in ramps])
    X0 = np.zeros((len(shapes), 2 * n))
    for i, sh in enumerate(shapes):
        h = sh.cr.shape[0]
        CR[i, :h], CI[i, :h] = sh.cr, sh.ci
        q, qd, qdd = np.zeros(n), np.zeros(n), np.zeros(n)
        K.gait_eval(0.0, G[i], sh.cr, sh.ci, N, q, qd, qdd)
        X0[i, 3:n], X0[i, n + 3 :] = q[3:], qd[3:]
    nsteps = round(duration / opts.dt)
    every = opts.record_every
    nrec = nsteps // every + 1
    rec_t = np.zeros((len(shapes), nrec))
    rec_x = np.zeros((len(shapes), nrec, 2 * n))
    status = np.zeros(len(shapes), dtype=np.int64)
    K.run_batch(
        X0,
        opts.dt,
        nsteps,
        every,
        0 if opts.mode == "prescribed" else 1,
        METHODS[opts.method],
        proto._free,
        G,
        CR,
        CI,
        proto._servo,
        proto.params.bodies,
        proto.params.segments,
        proto.params.scalars,
        opts.max_abs,
        rec_t,
        rec_x,
        status,
        proto._smodel,
        proto._sparams,
        proto._sstate,
    )
    head = rec_x[:, :, [0, 1, 2, n, n + 1, n + 2]]
    return BatchResult(rec_t[0], head, status)
