"""The body wave: analytic derivatives against central differences, and the travel direction."""

from __future__ import annotations

import numpy as np
import pytest

from caranx.design import BodyWave
from caranx.wave import (
    posture_times,
    wave_d2y_dt2,
    wave_d2y_dx2,
    wave_d2y_dxdt,
    wave_dy_dt,
    wave_dy_dx,
    wave_y,
    wave_y_and_slope,
)

WAVES = [
    BodyWave(c1=0.3, c2=0.0, k=13.6, f=1.0),
    BodyWave(c1=0.1, c2=0.9, k=8.0, f=2.5, phase_sign=1),
]


@pytest.mark.parametrize("w", WAVES)
def test_derivatives_match_finite_differences(w):
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 0.4, 50)
    t = rng.uniform(0, 2, 50)
    h = 1e-5
    fd_x = (wave_y(w, x + h, t) - wave_y(w, x - h, t)) / (2 * h)
    fd_t = (wave_y(w, x, t + h) - wave_y(w, x, t - h)) / (2 * h)
    fd_xx = (wave_dy_dx(w, x + h, t) - wave_dy_dx(w, x - h, t)) / (2 * h)
    fd_tt = (wave_dy_dt(w, x, t + h) - wave_dy_dt(w, x, t - h)) / (2 * h)
    fd_xt = (wave_dy_dx(w, x, t + h) - wave_dy_dx(w, x, t - h)) / (2 * h)
    assert np.allclose(wave_dy_dx(w, x, t), fd_x, atol=1e-8)
    assert np.allclose(wave_dy_dt(w, x, t), fd_t, atol=1e-7)
    assert np.allclose(wave_d2y_dx2(w, x, t), fd_xx, atol=1e-6)
    assert np.allclose(wave_d2y_dt2(w, x, t), fd_tt, atol=1e-5)
    assert np.allclose(wave_d2y_dxdt(w, x, t), fd_xt, atol=1e-6)
    y, slope = wave_y_and_slope(w, x, t)
    assert np.array_equal(y, wave_y(w, x, t)) and np.array_equal(slope, wave_dy_dx(w, x, t))


def test_wave_broadcasts_x_against_t():
    w = WAVES[0]
    y = wave_y(w, np.linspace(0, 0.25, 7)[None, :], posture_times(w, 18)[:, None])
    assert y.shape == (18, 7)
    assert np.all(y[:, 0] == 0.0)


def test_default_crest_travels_from_head_to_tail():
    # A point of constant phase k x - w t moves to larger x as t grows.
    w = WAVES[0]
    x = np.linspace(0.0, 0.4, 4001)
    crest = []
    for t in (0.0, 0.05):
        yy = wave_y(w, x, t) / np.maximum(x, 1e-9)
        crest.append(x[np.argmax(yy[:2000])])
    assert crest[1] > crest[0]
    assert np.isclose(crest[1] - crest[0], 0.05 * w.omega / w.k, atol=2e-4)


def test_posture_times_cover_one_period():
    w = BodyWave(c1=0.3, c2=0.0, k=13.6, f=2.0)
    t = posture_times(w, 18)
    assert t.shape == (18,) and t[0] == 0 and np.isclose(t[1], 1 / 36) and t[-1] < 0.5
