"""The fixed-head tail: sympy derivation vs the numeric twin vs the numba kernels, and physics."""

from __future__ import annotations

import numpy as np
import pytest

from caranx.dynamics import symbolic
from caranx.dynamics.tail import TailModel, TailParams, tail_kernels
from caranx.errors import ParameterError
from caranx.presets import get_preset
from caranx.simulate.integrators import integrate_adaptive

NS = [1, 2, 4, pytest.param(7, marks=pytest.mark.slow)]


def _model(n: int, rng: np.random.Generator, **kw) -> TailModel:
    l = rng.uniform(0.03, 0.1, n)
    p = TailParams(
        length_m=l,
        mass_kg=rng.uniform(0.03, 0.2, n),
        inertia_kgm2=rng.uniform(1e-5, 1e-4, n),
        com_m=l * rng.uniform(0.2, 0.8, n),
        drag_area_m2=rng.uniform(1e-3, 5e-3, n),
        **kw,
    )
    return TailModel(p)


def _state(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    return rng.uniform(-1.0, 1.0, n), rng.uniform(-6.0, 6.0, n)


@pytest.mark.parametrize("n", NS)
@pytest.mark.parametrize("drag", ["per_link", "lumped"])
def test_sympy_equals_numeric_twin(n: int, drag: str) -> None:
    rng = np.random.default_rng(100 + n)
    model = _model(
        n,
        rng,
        drag=drag,
        joint_damping_nms=0.003,
        gravity_m_s2=(3.0, -4.0, -8.0),
        armature_kgm2=rng.uniform(0, 1e-3, n),
    )
    for _ in range(3):
        q, qd = _state(n, rng)
        s = symbolic.evaluate(model, q, qd)
        np.testing.assert_allclose(s["D"], model.mass_matrix(q), rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(s["C"], model.coriolis_matrix(q, qd), rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(s["G"], model.gravity(q), rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(s["F"], model.drag(q, qd), rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(s["dD"], model.mass_matrix_derivative(q), rtol=1e-10, atol=1e-13)
        # Lagrange's equations: forcing = -(C qd + G), i.e. C from the Christoffel symbols
        np.testing.assert_allclose(s["forcing"], -(s["C"] @ qd + s["G"]), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_derivation_equals_lagranges_method(n: int) -> None:
    import sympy as sp

    rng = np.random.default_rng(n)
    model = _model(n, rng, gravity_m_s2=(2.0, 1.0, 0.0))
    eq = symbolic.derive(n)
    mm, forcing, q_sym, qd_sym = symbolic.lagranges_method(n)
    args = (eq.q, eq.qd, [*eq.param_values(model)])
    pv = eq.param_values(model)
    f_mm = sp.lambdify((q_sym, qd_sym, list(_param_symbols(eq))), mm)
    f_fo = sp.lambdify((q_sym, qd_sym, list(_param_symbols(eq))), forcing)
    del args
    q, qd = _state(n, rng)
    s = symbolic.evaluate(model, q, qd)
    np.testing.assert_allclose(np.asarray(f_mm(q, qd, pv), float), s["D"], rtol=1e-11, atol=1e-15)
    np.testing.assert_allclose(
        np.asarray(f_fo(q, qd, pv), float).ravel(), s["forcing"], rtol=1e-10, atol=1e-13
    )


def _param_symbols(eq: symbolic.TailEquations):
    p = eq.params
    return [*p["l"], *p["r"], *p["m"], *p["I"], *p["k"], *p["scalars"], *p["J_r"]]


@pytest.mark.parametrize("n", [1, 2, 4, 7])
@pytest.mark.parametrize("drag", ["per_link", "lumped", "none"])
def test_numba_kernel_equals_numpy(n: int, drag: str) -> None:
    rng = np.random.default_rng(7 * n)
    model = _model(
        n,
        rng,
        drag=drag,
        joint_damping_nms=0.002,
        gravity_m_s2=(1.0, 2.0, -9.0),
        armature_kgm2=rng.uniform(0, 1e-3, n),
    )
    k = tail_kernels()
    out = np.empty(n)
    for _ in range(5):
        q, qd = _state(n, rng)
        tau = rng.normal(0, 0.2, n)
        k.qdd(q, qd, tau, *model.kernel_args(), out)
        np.testing.assert_allclose(out, model.qdd(q, qd, tau), rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_mass_matrix_spd_and_skew_symmetry(n: int) -> None:
    rng = np.random.default_rng(3 * n)
    model = _model(n, rng)
    for _ in range(10):
        q, qd = _state(n, rng)
        D = model.mass_matrix(q)
        np.testing.assert_allclose(D, D.T, atol=1e-16)
        assert np.linalg.eigvalsh(D)[0] > 0
        Ddot = np.tensordot(qd, model.mass_matrix_derivative(q), axes=1)
        # independent check of dD/dq by central differences
        h = 1e-6
        fd = (model.mass_matrix(q + h * qd) - model.mass_matrix(q - h * qd)) / (2 * h)
        np.testing.assert_allclose(Ddot, fd, rtol=1e-6, atol=1e-12)
        Nm = Ddot - 2.0 * model.coriolis_matrix(q, qd)
        np.testing.assert_allclose(Nm, -Nm.T, atol=1e-13)


@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_energy_conserved_without_drag(n: int) -> None:
    rng = np.random.default_rng(n)
    model = _model(n, rng, drag="none", gravity_m_s2=(9.81, 0.0, 0.0))
    q, qd = _state(n, rng)
    x0 = np.concatenate([q, qd])
    zero = np.zeros(n)
    _t, x = integrate_adaptive(
        lambda t, x: model.rhs(t, x, zero), x0, np.linspace(0, 2.0, 41), rtol=1e-11, atol=1e-12
    )
    e = np.array([model.energy(xi) for xi in x])
    scale = abs(e[0]) + 0.5 * x0[n:] @ model.mass_matrix(q) @ x0[n:] + 1e-9
    assert np.max(np.abs(e - e[0])) / scale < 1e-8
    # and the state really moved
    assert np.max(np.abs(x[:, :n] - q)) > 0.1


def test_single_link_pendulum_frequency() -> None:
    # one link hanging along +x (gravity along frame-0 x): w^2 = m g r / (m r^2 + I)
    m, r, l, inertia, g = 0.2, 0.04, 0.1, 3e-4, 9.81
    model = TailModel(
        TailParams([l], [m], [inertia], [r], [0.0], drag="none", gravity_m_s2=(g, 0, 0))
    )
    w = np.sqrt(m * g * r / (m * r**2 + inertia))
    T = 2 * np.pi / w
    a = 1e-4
    _t, x = integrate_adaptive(
        lambda t, x: model.rhs(t, x, np.zeros(1)),
        np.array([a, 0.0]),
        np.array([0.0, T / 2, T]),
        rtol=1e-12,
        atol=1e-14,
    )
    assert x[1, 0] == pytest.approx(-a, rel=1e-6)
    assert x[2, 0] == pytest.approx(a, rel=1e-6)


@pytest.mark.parametrize("drag", ["per_link", "lumped"])
def test_drag_power_balance(drag: str) -> None:
    # dE/dt = tau . qd - F_D . qd: drag only dissipates, and exactly at that rate
    rng = np.random.default_rng(5)
    model = _model(4, rng, drag=drag, joint_damping_nms=0.001)
    for _ in range(5):
        q, qd = _state(4, rng)
        P = model.drag(q, qd) @ qd
        assert P > 0
        tau = rng.normal(0, 0.1, 4)
        x = np.concatenate([q, qd])
        xd = model.rhs(0.0, x, tau)
        h = 1e-6
        dE = (model.energy(x + h * xd) - model.energy(x - h * xd)) / (2 * h)
        assert dE == pytest.approx(tau @ qd - P, rel=1e-6, abs=1e-12)


def test_inverse_dynamics_round_trip_and_design() -> None:
    model = TailModel.from_design(get_preset("paper"))
    rng = np.random.default_rng(1)
    q, qd = _state(4, rng)
    tau = rng.normal(0, 0.3, 4)
    np.testing.assert_allclose(model.inverse(q, qd, model.qdd(q, qd, tau)), tau, atol=1e-12)
    p = model.params
    assert p.drag_area_m2[0] == pytest.approx(0.0625 * (0.09 + 0.0725) / 2)
    np.testing.assert_allclose(p.inertia_kgm2, p.mass_kg * p.length_m**2 / 12)


def test_bad_parameters() -> None:
    with pytest.raises(ParameterError, match="inertia_kgm2"):
        TailParams([0.1], [0.1], [0.0], [0.05], [0.0])
    with pytest.raises(ParameterError, match=r"com_m\[0\]"):
        TailParams([0.1], [0.1], [1e-4], [0.2], [0.0])
    with pytest.raises(ParameterError, match="drag"):
        TailParams([0.1], [0.1], [1e-4], [0.05], [0.0], drag="viscous")
    tiny = TailModel(
        TailParams([0.1, 0.1], [1e-300, 1e-300], [1e-300, 1e-300], [0.05, 0.05], [0, 0])
    )
    with pytest.raises(ParameterError, match="singular"):
        tiny.check_mass_matrix()
