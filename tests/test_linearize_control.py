"""Linearisation (exact vs finite differences), pole placement, LQR cost, and their errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from caranx.control.statefeedback import default_poles, lqr, place
from caranx.dynamics.tail import TailModel, TailParams
from caranx.errors import ParameterError
from caranx.linearize import linearize, linearize_tail
from caranx.presets import get_preset


def _model(n: int, rng: np.random.Generator, **kw) -> TailModel:
    l = rng.uniform(0.03, 0.1, n)
    return TailModel(
        TailParams(
            l,
            rng.uniform(0.03, 0.2, n),
            rng.uniform(1e-5, 1e-4, n),
            l * 0.5,
            rng.uniform(1e-3, 5e-3, n),
            **kw,
        )
    )


def _design(n: int):
    return get_preset("paper").with_overrides(links_m=[0.25 / n] * n)


@pytest.mark.parametrize("n", [1, 2, 4, 7])
@pytest.mark.parametrize("drag", ["per_link", "lumped"])
def test_exact_linearisation_equals_finite_differences(n: int, drag: str) -> None:
    rng = np.random.default_rng(n)
    model = _model(
        n,
        rng,
        drag=drag,
        joint_damping_nms=0.004,
        gravity_m_s2=(2.0, -3.0, 0.0),
        armature_kgm2=1e-4,
    )
    x0 = np.concatenate([rng.uniform(-0.8, 0.8, n), rng.uniform(-4, 4, n)])
    u0 = rng.normal(0, 0.1, n)
    ex = linearize(model, x0, u0, method="exact")
    fd = linearize(model, x0, u0, method="fd")
    scale = np.max(np.abs(ex.A))
    np.testing.assert_allclose(ex.A, fd.A, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(ex.B, fd.B, rtol=1e-6, atol=1e-9 * np.max(np.abs(ex.B)))


@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_rest_linearisation_is_coupled_double_integrators(n: int) -> None:
    design = _design(n)
    ss = linearize_tail(design, about="rest")
    model = TailModel.from_design(design)
    D0 = model.mass_matrix(np.zeros(n))
    expected = np.zeros((2 * n, 2 * n))
    expected[:n, n:] = np.eye(n)
    np.testing.assert_allclose(ss.A, expected, atol=1e-12)
    np.testing.assert_allclose(ss.B[n:], np.linalg.inv(D0), rtol=1e-12)
    np.testing.assert_allclose(ss.B[:n], 0.0)
    np.testing.assert_allclose(ss.C, np.hstack([np.eye(n), np.zeros((n, n))]))
    assert np.allclose(ss.eigenvalues, 0.0)
    assert ss.controllable and ss.controllability_rank == 2 * n
    # with joint damping b the velocity block is -D0^-1 b
    b = 0.02
    ssb = linearize_tail(design, about="rest", joint_damping_nms=b)
    np.testing.assert_allclose(ssb.A[n:, n:], -np.linalg.inv(D0) * b, rtol=1e-12)
    # the python-control bridge has the same poles
    sys = ssb.to_control()
    np.testing.assert_allclose(
        np.sort_complex(sys.poles()), np.sort_complex(ssb.eigenvalues), atol=1e-8
    )


def test_equivalent_linear_damping_matches_energy_per_cycle() -> None:
    # k |v| v on v = V sin(w t) dissipates as much per cycle as c_eq v with c_eq = 8/(3 pi) k V
    k, V, w = 2.7, 0.3, 2 * math.pi
    t = np.linspace(0, 1, 20001)[:-1]
    vv = V * np.sin(w * t)
    e_quad = np.mean(k * np.abs(vv) * vv * vv)
    c_eq = 8 / (3 * math.pi) * k * V
    assert e_quad == pytest.approx(np.mean(c_eq * vv * vv), rel=1e-6)


def test_swimming_linearisation_damps_the_rates() -> None:
    design = get_preset("paper")
    ss = linearize_tail(design, about="swimming")
    ev = ss.eigenvalues
    n = 4
    assert np.sum(np.abs(ev) < 1e-9) == n  # the angles stay free (no stiffness)
    assert np.all(ev[np.abs(ev) >= 1e-9].real < 0)  # the rates are damped by c_eq
    c_eq = np.array(ss.info["c_eq_ns_m"])
    V = np.array(ss.info["normal_velocity_amplitude_m_s"])
    k = TailModel.from_design(design).params.drag_coef
    np.testing.assert_allclose(c_eq, 8 / (3 * math.pi) * k * V)
    assert np.all(np.diff(V) > 0)  # the wave grows towards the tail
    with pytest.raises(ParameterError, match="about"):
        linearize_tail(design, about="cruising")


@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_placed_poles_are_the_closed_loop_eigenvalues(n: int) -> None:
    ss = linearize_tail(_design(n), about="rest", joint_damping_nms=0.01)
    poles = default_poles(n, 25.0, 0.7)
    K = place(ss.A, ss.B, poles)
    ev = np.linalg.eigvals(ss.A - ss.B @ K)
    np.testing.assert_allclose(np.sort_complex(ev), np.sort_complex(poles), rtol=1e-7)


def test_pole_placement_errors() -> None:
    ss = linearize_tail(_design(1), about="rest")  # rank B = 1
    with pytest.raises(ParameterError, match="repeated 2 times, more than rank"):
        place(ss.A, ss.B, [-3.0, -3.0])
    with pytest.raises(ParameterError, match="conjugate"):
        place(ss.A, ss.B, [-3.0 + 1j, -3.0 + 2j])
    with pytest.raises(ParameterError, match="finite"):
        place(ss.A, ss.B, [-3.0, np.nan])
    with pytest.raises(ParameterError, match="2 poles"):
        place(ss.A, ss.B, [-3.0])
    A = np.diag([1.0, -2.0])
    B = np.array([[1.0], [0.0]])  # the second mode is not reachable
    with pytest.raises(ParameterError, match="not controllable"):
        place(A, B, [-1.0, -3.0])
    with pytest.raises(ParameterError, match="stabilisable"):
        lqr(np.diag([1.0, 2.0]), np.array([[1.0], [0.0]]), np.eye(2), np.eye(1))
    with pytest.raises(ParameterError, match="positive definite"):
        lqr(ss.A, ss.B, np.eye(2), np.zeros((1, 1)))


@pytest.mark.parametrize("n", [1, 2, 4])
def test_lqr_cost_equals_x0_S_x0(n: int) -> None:
    from caranx.simulate.integrators import integrate_adaptive

    ss = linearize_tail(_design(n), about="swimming", joint_damping_nms=0.005)
    rng = np.random.default_rng(n)
    Q = np.diag(rng.uniform(1, 100, 2 * n))
    R = np.diag(rng.uniform(1, 10, n))
    K, S, E = lqr(ss.A, ss.B, Q, R)
    Acl = ss.A - ss.B @ K
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(Acl)), np.sort_complex(E), rtol=1e-8
    )
    x0 = rng.normal(0, 0.2, 2 * n)

    def f(t: float, z: np.ndarray) -> np.ndarray:
        x = z[:-1]
        u = -K @ x
        return np.concatenate([Acl @ x, [x @ Q @ x + u @ R @ u]])

    t_end = 30.0 / np.min(np.abs(E.real))
    _, z = integrate_adaptive(
        f, np.concatenate([x0, [0.0]]), np.array([0.0, t_end]), rtol=1e-10, atol=1e-13, max_abs=1e12
    )
    assert z[-1, -1] == pytest.approx(x0 @ S @ x0, rel=1e-6)
