"""Periodic references: interpolation through the rows, exact derivatives, held playback."""

from __future__ import annotations

import numpy as np
import pytest

from caranx.errors import ParameterError
from caranx.reference import PeriodicReference
from caranx.table import compute_joint_table, joint_table


def _signal(t, T):
    w = 2 * np.pi / T
    return (
        np.stack(
            [0.3 * np.sin(w * t) + 0.1 * np.cos(2 * w * t), 0.2 * np.cos(w * t - 0.5)], axis=-1
        ),
        np.stack(
            [0.3 * w * np.cos(w * t) - 0.2 * w * np.sin(2 * w * t), -0.2 * w * np.sin(w * t - 0.5)],
            axis=-1,
        ),
        np.stack(
            [
                -0.3 * w**2 * np.sin(w * t) - 0.4 * w**2 * np.cos(2 * w * t),
                -0.2 * w**2 * np.cos(w * t - 0.5),
            ],
            axis=-1,
        ),
    )


@pytest.mark.parametrize("M", [7, 8, 18])
def test_fourier_is_exact_for_band_limited_signals(M):
    T = 0.8
    samples = _signal(np.arange(M) * T / M, T)[0]
    ref = PeriodicReference(samples, period_s=T)
    t = np.linspace(-1.0, 2.0, 101)
    for got, want in zip(ref(t), _signal(t, T), strict=True):
        assert np.allclose(got, want, atol=1e-12)


def test_spline_passes_through_rows_and_is_periodic():
    T = 1.0
    samples = _signal(np.arange(18) / 18, T)[0]
    ref = PeriodicReference(samples, period_s=T, kind="spline")
    q, _qd, _ = ref(np.arange(18) / 18)
    assert np.allclose(q, samples, atol=1e-13)
    a = ref(np.array([0.0, 1.0, 2.0]))
    assert np.allclose(a[0][0], a[0][1]) and np.allclose(a[1][0], a[1][2])
    assert np.allclose(ref(np.array([0.37]))[1], _signal(np.array([0.37]), T)[1], atol=0.05)


def test_hold_plays_each_row_for_t_over_m(paper):
    table = joint_table(paper)
    dt = table.row_period_s
    t = np.array([0.0, 0.5 * dt, 0.999 * dt, dt, 17.5 * dt, 18 * dt])
    q, qd, qdd = table.at(t, kind="hold")
    assert np.array_equal(q[[0, 1, 2]], table.angles_rad[[0, 0, 0]])
    assert np.array_equal(q[3], table.angles_rad[1]) and np.array_equal(q[4], table.angles_rad[17])
    assert np.array_equal(q[5], table.angles_rad[0]) and not qd.any() and not qdd.any()


def test_table_reference_rates_match_differences_and_the_wave_fit(paper):
    table = joint_table(paper)
    t = np.linspace(0.0, 1.0, 41)
    _q, qd, qdd = table.at(t)
    assert np.allclose(table.at(table.times_s)[0], table.angles_rad, atol=1e-12)
    h = 1e-5
    assert np.allclose((table.at(t + h)[0] - table.at(t - h)[0]) / (2 * h), qd, atol=1e-6)
    assert np.allclose((table.at(t + h)[1] - table.at(t - h)[1]) / (2 * h), qdd, atol=1e-4)
    # Between the rows the smooth reference stays close to the continuous-wave fit.
    dense = compute_joint_table(paper.gait.wave, paper.fish.link_lengths, M=360)
    between = table.at(dense.times_s)[0]
    assert np.max(np.abs(between - dense.angles_rad)) < np.radians(0.5)


def test_bad_reference_input():
    with pytest.raises(ParameterError, match="kind"):
        PeriodicReference(np.zeros((4, 1)), period_s=1.0, kind="linear")
    with pytest.raises(ParameterError, match="period_s"):
        PeriodicReference(np.zeros((4, 1)), period_s=0.0)
    with pytest.raises(ParameterError, match="shape"):
        PeriodicReference(np.zeros((1, 2)), period_s=1.0)
