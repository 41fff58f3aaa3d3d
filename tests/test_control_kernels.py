"""PID and servo model: the readable classes, their numba kernels, and their physics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from caranx.control.pid import PID, pid_kernel, pid_new_state
from caranx.control.servo import (
    ServoLoop,
    ServoModel,
    envelope_kernel,
    servo_kernel,
    servo_new_state,
    torque_envelope,
)
from caranx.design import Servo
from caranx.errors import ParameterError


@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_pid_class_equals_kernel(n: int) -> None:
    rng = np.random.default_rng(n)
    pid = PID(
        rng.uniform(1, 5, n),
        rng.uniform(0, 50, n),
        rng.uniform(0, 0.2, n),
        dt=1e-3,
        tf=rng.uniform(0, 5e-3, n),
        u_min=-0.5,
        u_max=0.5,
        n_joints=n,
    )
    state = pid_new_state(n)
    out = np.empty(n)
    for k in range(400):
        e = np.sin(0.05 * k + np.arange(n)) * 0.3 + rng.normal(0, 0.01, n)
        u = pid.step(e)
        pid_kernel(state, pid.gains, e, pid.dt, out)
        np.testing.assert_allclose(out, u, rtol=0, atol=1e-13)
        np.testing.assert_allclose(state, pid.kernel_state(), rtol=0, atol=1e-13)
    assert np.any(np.abs(out) == 0.5)  # saturation was exercised


def test_pid_integral_of_constant_error_and_filtered_derivative() -> None:
    dt = 1e-3
    pid = PID(0.0, 3.0, 0.0, dt=dt)
    for _ in range(1000):
        u = pid.step(np.array([0.2]))
    assert u[0] == pytest.approx(3.0 * 0.2 * 1.0, rel=1e-12)  # ki * e * t
    # a ramp error e = s t: the filtered derivative converges to kd s with time constant tf
    tf, kd, s = 0.01, 0.5, 2.0
    pid = PID(0.0, 0.0, kd, dt=dt, tf=tf)
    out = [pid.step(np.array([s * k * dt]))[0] for k in range(300)]
    assert out[0] == 0.0  # no derivative kick on the first tick
    assert out[-1] == pytest.approx(kd * s, rel=1e-6)
    # after one time constant, ~1 - exp(-1) of the final value (backward Euler: 1 - (tf/(tf+dt))^n)
    n = int(tf / dt)
    assert out[n] == pytest.approx(kd * s * (1 - (tf / (tf + dt)) ** n), rel=1e-9)


def test_pid_anti_windup_releases_without_overshoot_delay() -> None:
    dt = 1e-3
    clamped = PID(1.0, 50.0, 0.0, dt=dt, u_min=-1.0, u_max=1.0)
    for _ in range(2000):  # long saturation
        clamped.step(np.array([5.0]))
    # the integral stopped growing once the output saturated: the integral stays below the limit
    assert clamped.integral[0] <= 1.0 + 50.0 * 5.0 * dt
    # as soon as the error changes sign the output leaves saturation within one tick
    u = clamped.step(np.array([-0.5]))
    assert u[0] < 1.0


def test_pid_bad_input() -> None:
    with pytest.raises(ParameterError, match="kp"):
        PID(-1.0, 0.0, 0.0, dt=1e-3)
    with pytest.raises(ParameterError, match="u_min < u_max"):
        PID(1.0, 0.0, 0.0, dt=1e-3, u_min=1.0, u_max=-1.0)
    with pytest.raises(ParameterError, match="dt"):
        PID(1.0, 0.0, 0.0, dt=0.0)


@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_servo_class_equals_kernel(n: int) -> None:
    rng = np.random.default_rng(10 + n)
    servos = tuple(Servo(direction=(1 if j % 2 == 0 else -1)) for j in range(n))
    model = ServoModel(servos, ServoLoop(loop_rate_hz=200.0, kd_nms_rad=0.01), dt=1e-3)
    state = servo_new_state(n)
    out = np.empty(n)
    for k in range(300):
        t = k * 1e-3
        q = 0.3 * np.sin(6 * t + np.arange(n))
        qd = 1.8 * np.cos(6 * t + np.arange(n)) + rng.normal(0, 2, n)
        cmd = 0.4 * np.sin(7 * t) + rng.normal(0, 0.05, n)
        tau = model.torque(t, q, qd, cmd)
        servo_kernel(state, model.params, t, q, qd, cmd, out)
        np.testing.assert_allclose(out, tau, rtol=0, atol=1e-13)
        np.testing.assert_allclose(state, model.kernel_state(), rtol=0, atol=1e-12)
    tau_req = rng.normal(0, 2, n)
    env = np.empty(n)
    envelope_kernel(tau_req, qd, model.params, env)
    np.testing.assert_allclose(env, torque_envelope(tau_req, qd, servos), atol=1e-15)


def test_servo_motor_limits_and_dead_band() -> None:
    s = Servo()
    model = ServoModel((s,), dt=1e-3)
    # full duty at rest: the stall torque; at the no-load speed: zero torque
    assert model.torque(0.0, np.array([0.0]), np.array([0.0]), np.array([1.0]))[0] == pytest.approx(
        s.torque_limit_nm
    )
    model.reset()
    assert model.torque(0.0, np.array([0.0]), np.array([s.speed_limit_rad_s]), np.array([1.0]))[
        0
    ] == pytest.approx(0.0, abs=1e-12)
    # inside the dead band the motor is off (only back-EMF at qd != 0)
    model.reset()
    small = 0.5 * s.deadband_rad
    assert model.torque(0.0, np.array([0.0]), np.array([0.0]), np.array([small]))[0] == 0.0
    # envelope: a torque source cannot push faster than w0, and brakes at most with the stall torque
    env = torque_envelope(
        [5.0, -5.0], [s.speed_limit_rad_s * 0.5, s.speed_limit_rad_s * 0.5], (s, s)
    )
    np.testing.assert_allclose(env, [0.5 * s.torque_limit_nm, -s.torque_limit_nm])


def test_servo_quantises_and_latches_the_command() -> None:
    s = Servo()
    loop = ServoLoop(pulse_resolution_us=10.0)
    model = ServoModel((s,), loop, dt=1e-3)
    cmd = np.array([0.123456])
    ang = model.command_angle(cmd)[0]
    pulse = s.pulse_us(ang)
    assert pulse % 10.0 == pytest.approx(0.0, abs=1e-9)
    assert abs(ang - cmd[0]) <= 5.0 / s.pulse_us_per_rad + 1e-12  # half a quantum
    # the command is latched for one frame (20 ms at 50 Hz)
    model.reset()
    zero = np.array([0.0])
    model.torque(0.0, zero, zero, np.array([0.2]))
    model.torque(0.010, zero, zero, np.array([-0.2]))
    assert model.latched_rad[0] > 0
    model.torque(0.020, zero, zero, np.array([-0.2]))
    assert model.latched_rad[0] < 0
    # angle range: a command beyond the stop is clipped to it
    assert model.command_angle(np.array([2.0]))[0] == pytest.approx(s.angle_max_rad)
    assert math.isclose(model.command_angle(np.array([-2.0]))[0], s.angle_min_rad)
