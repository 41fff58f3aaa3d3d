"""The joint table: MODEL.md §3's properties, an independent reference, and property tests."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from caranx.design import BodyWave
from caranx.errors import ParameterError
from caranx.fit import fit_chain
from caranx.kinematics import joint_points
from caranx.table import compute_joint_table, joint_table
from caranx.wave import wave_y

PAPER_WAVE = BodyWave(c1=0.3, c2=0.0, k=13.6, f=1.0)
NS = [1, 2, 4, 7]


def reference_chord_table(wave, lengths, M):
    """An independent, loop-per-posture chord fit with SciPy's brentq (the slow oracle)."""
    out = np.zeros((M, len(lengths)))
    for i in range(M):
        t = i / (M * wave.f)
        x0 = y0 = phi_prev = 0.0
        for j, length in enumerate(lengths):

            def g(x, x0=x0, y0=y0, t=t, length=length):
                return (x - x0) ** 2 + (float(wave_y(wave, x, t)) - y0) ** 2 - length**2

            grid = np.linspace(x0, x0 + length, 2001)[1:]
            k = next(i for i, xx in enumerate(grid) if g(xx) >= 0)
            lo = x0 if k == 0 else grid[k - 1]
            x1 = brentq(g, lo + 1e-15, grid[k], xtol=1e-15, rtol=1e-15)
            y1 = float(wave_y(wave, x1, t))
            phi = math.atan2(y1 - y0, x1 - x0)
            out[i, j] = phi - phi_prev
            x0, y0, phi_prev = x1, y1, phi
    return out


def test_default_table_matches_an_independent_chord_fit_to_1e6_deg(paper):
    table = joint_table(paper)
    ref = reference_chord_table(paper.gait.wave, paper.fish.link_lengths, paper.gait.M)
    assert table.angles_rad.shape == (18, 4)
    assert np.max(np.abs(table.angles_deg - np.degrees(ref))) < 1e-6


@pytest.mark.parametrize("n", NS)
@pytest.mark.parametrize("method", ["chord", "area"])
def test_forward_kinematics_reproduces_fitted_points(n, method):
    lengths = np.full(n, 0.25 / n)
    table = compute_joint_table(PAPER_WAVE, lengths, M=18, method=method)
    assert np.max(np.abs(joint_points(lengths, table.angles_rad) - table.joint_points_m)) < 1e-12
    seg = np.linalg.norm(np.diff(table.joint_points_m, axis=1), axis=-1)
    assert np.allclose(seg, lengths, atol=1e-12)


@pytest.mark.parametrize("n", NS)
def test_chord_joints_lie_on_the_curve(n):
    lengths = np.full(n, 0.25 / n)
    table = compute_joint_table(PAPER_WAVE, lengths, M=18)
    p = table.joint_points_m
    assert np.max(np.abs(p[..., 1] - wave_y(PAPER_WAVE, p[..., 0], table.times_s[:, None]))) < 1e-12
    assert np.all(np.diff(p[..., 0], axis=1) > 0)


@pytest.mark.parametrize("n", NS)
@pytest.mark.parametrize("method", ["chord", "area"])
def test_second_half_period_mirrors_the_first_for_c2_zero(n, method):
    table = compute_joint_table(PAPER_WAVE, np.full(n, 0.25 / n), M=18, method=method)
    assert np.max(np.abs(table.angles_rad[9:] + table.angles_rad[:9])) < 1e-9


@pytest.mark.parametrize("n", NS)
def test_first_joint_bounded_by_atan_c1(n):
    table = compute_joint_table(PAPER_WAVE, np.full(n, 0.25 / n), M=36)
    assert np.max(np.abs(table.angles_rad[:, 0])) <= math.atan(0.3) + 1e-12
    # and with many postures it comes close to the bound for short links
    if n == 7:
        assert np.max(np.abs(table.angles_deg[:, 0])) > 0.95 * math.degrees(math.atan(0.3))


@pytest.mark.parametrize("n", [2, 4, 7])
def test_each_joint_lags_the_one_ahead(n):
    # Phase of each joint's first harmonic: a head-to-tail wave means increasing lag.
    table = compute_joint_table(PAPER_WAVE, np.full(n, 0.25 / n), M=36)
    c = np.fft.rfft(table.link_angles_rad, axis=0)[1]
    lag = np.unwrap(-np.angle(c))
    assert np.all(np.diff(lag) > 0)


def test_frequency_sets_only_the_row_period():
    a = compute_joint_table(PAPER_WAVE, np.full(4, 0.0625), M=18)
    w2 = BodyWave(c1=0.3, c2=0.0, k=13.6, f=2.5)
    b = compute_joint_table(w2, np.full(4, 0.0625), M=18)
    assert np.allclose(a.angles_rad, b.angles_rad, atol=1e-14)
    assert math.isclose(a.row_period_s, 1 / 18) and math.isclose(b.row_period_s, 1 / 45)
    assert math.isclose(a.row_period_s * 1e3, 55.5556, rel_tol=1e-5)


@pytest.mark.parametrize("method", ["chord", "area"])
def test_plus_phase_equals_rows_reversed(method):
    plus = BodyWave(c1=0.3, c2=0.5, k=13.6, f=1.0, phase_sign=1)
    minus = BodyWave(c1=0.3, c2=0.5, k=13.6, f=1.0, phase_sign=-1)
    M = 18
    a = compute_joint_table(plus, np.full(4, 0.0625), M=M, method=method).angles_rad
    b = compute_joint_table(minus, np.full(4, 0.0625), M=M, method=method).angles_rad
    idx = (M - np.arange(M)) % M
    assert np.max(np.abs(a - b[idx])) < 1e-9


def test_area_fit_differs_from_chord_by_up_to_about_nine_degrees(paper):
    # MODEL.md §3: "the two methods differ by up to ~9 degrees" for the paper's parameters.
    chord = joint_table(paper)
    area = compute_joint_table(paper.gait.wave, paper.fish.link_lengths, M=18, method="area")
    diff = np.max(np.abs(area.angles_deg - chord.angles_deg))
    assert 6.0 < diff < 12.0


def test_area_fit_minimises_the_integrated_gap(paper):
    # Perturbing any link direction of the area fit (others re-fitted) increases link 1's gap.
    from caranx.fit import _area_cost

    t = np.array([0.0, 0.3])
    fit = fit_chain(paper.gait.wave, paper.fish.link_lengths, t, method="area")
    x0 = y0 = np.zeros(2)
    best = _area_cost(paper.gait.wave, x0, y0, 0.0625, fit.phi[:, :1], t)[:, 0]
    for d in (-1e-3, 1e-3):
        worse = _area_cost(paper.gait.wave, x0, y0, 0.0625, fit.phi[:, :1] + d, t)[:, 0]
        assert np.all(worse > best)


def test_area_fit_has_a_smaller_gap_than_chord_on_link_one(paper):
    from caranx.fit import _area_cost

    t = np.linspace(0, 1, 9, endpoint=False)
    a = fit_chain(paper.gait.wave, [0.0625], t, method="area")
    c = fit_chain(paper.gait.wave, [0.0625], t, method="chord")
    z = np.zeros(t.size)
    ga = _area_cost(paper.gait.wave, z, z, 0.0625, a.phi, t)[:, 0]
    gc = _area_cost(paper.gait.wave, z, z, 0.0625, c.phi, t)[:, 0]
    assert np.all(ga <= gc + 1e-12)


def test_bias_is_added_to_every_row(paper):
    base = joint_table(paper)
    biased = joint_table(paper.with_overrides(bias_rad=[0.1, 0.0, -0.05, 0.0]))
    assert np.allclose(biased.angles_rad - base.angles_rad, [0.1, 0.0, -0.05, 0.0])
    assert np.allclose(joint_points(base.link_lengths_m, biased.angles_rad), biased.joint_points_m)


def test_fit_error_is_zero_at_the_joints_and_positive_between(paper):
    table = joint_table(paper)
    assert np.all(table.fit_error_max_m > 0) and np.all(
        table.fit_error_rms_m < table.fit_error_max_m
    )
    straight = compute_joint_table(BodyWave(c1=1e-9, c2=0.0, k=13.6, f=1.0), [0.1, 0.1], M=4)
    assert straight.fit_error_max_m.max() < 1e-9


def test_servo_check_names_joint_row_and_excess(paper):
    import dataclasses

    slow = dataclasses.replace(paper.fish.servos[0], speed_limit_rad_s=3.0, angle_max_rad=0.5)
    table = joint_table(paper)
    check = table.check_servos([slow] * 4)
    assert not check.ok
    v = next(v for v in check.violations if v.quantity == "angle")
    assert v.value > math.degrees(0.5) and math.isclose(v.excess, v.value - math.degrees(0.5))
    assert f"joint {v.joint}, row {v.row}" in str(v)
    speeds = [v for v in check.violations if v.quantity == "speed"]
    assert all(abs(table.joint_speed_rad_s[v.row, v.joint - 1]) > 3.0 for v in speeds)
    assert joint_table(paper).check_servos(paper.fish.servos).ok


def test_joint_speed_is_the_row_to_row_rate(paper):
    table = joint_table(paper)
    assert np.allclose(table.joint_speed_rad_s[3], (table.angles_rad[4] - table.angles_rad[3]) * 18)
    assert np.allclose(
        table.joint_speed_rad_s[-1], (table.angles_rad[0] - table.angles_rad[-1]) * 18
    )


@pytest.mark.parametrize("bad", [{"M": 1}, {"link_lengths": []}, {"link_lengths": [0.1, 0.0]}])
def test_bad_table_input(bad):
    kw = {"M": 18, "link_lengths": [0.1]} | bad
    with pytest.raises(ParameterError):
        compute_joint_table(PAPER_WAVE, kw.pop("link_lengths"), **kw)


@settings(max_examples=40, deadline=None)
@given(
    c1=st.floats(0.01, 0.5),
    c2=st.floats(-1.0, 2.0),
    k=st.floats(2.0, 25.0),
    n=st.integers(1, 9),
    M=st.integers(2, 40),
    tail=st.floats(0.05, 0.6),
)
def test_chord_fit_properties_hold_over_parameter_ranges(c1, c2, k, n, M, tail):
    wave = BodyWave(c1=c1, c2=c2, k=k, f=1.0)
    lengths = np.full(n, tail / n)
    table = compute_joint_table(wave, lengths, M=M)
    p = table.joint_points_m
    assert np.all(np.isfinite(table.angles_rad))
    assert np.allclose(np.linalg.norm(np.diff(p, axis=1), axis=-1), lengths, atol=1e-11)
    assert np.max(np.abs(p[..., 1] - wave_y(wave, p[..., 0], table.times_s[:, None]))) < 1e-11
    assert np.max(np.abs(joint_points(lengths, table.angles_rad) - p)) < 1e-11
    assert np.all(np.diff(p[..., 0], axis=1) > 0)
    if c2 == 0.0:
        assert np.max(np.abs(table.angles_rad[:, 0])) <= math.atan(c1) + 1e-12
