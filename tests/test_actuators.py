"""Properties of the actuator chain (MODEL.md section 4)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from riser_gym.actuators import (
    ActuatorChain,
    Fault,
    HysteresisQuantizer,
    Saturation,
    UnknownGain,
    level_magnitude,
)
from riser_gym.params import ActuatorParams, FaultSchedule

rhos = st.floats(0.05, 0.95)
umins = st.floats(1.0, 1e4)
inputs = st.lists(st.floats(-1e7, 1e7, allow_nan=False), min_size=1, max_size=60)


def output_set(q, umax):
    j = int(math.log(max(umax, q.u_min) / q.u_min) / math.log(1 / q.rho)) + 3
    lv = q.levels(2 * j)
    return np.concatenate([[0.0], lv, -lv])


@settings(max_examples=200, deadline=None)
@given(rhos, umins, inputs)
def test_output_in_level_set_and_error_bound(rho, u_min, us):
    q = HysteresisQuantizer(rho, u_min)
    allowed = output_set(q, max(abs(u) for u in us))
    for u in us:
        y = q(u)
        assert np.min(np.abs(allowed - y)) <= 1e-9 * max(1.0, abs(y))
        if abs(u) > u_min:
            assert abs(y - u) <= q.delta * abs(u) * (1 + 1e-12)
        else:
            assert abs(y - u) <= u_min * (1 + 1e-12)
        assert y == 0.0 or np.sign(y) == np.sign(u)


def test_levels_tile():
    q = HysteresisQuantizer(0.6, 2e3)
    d = q.delta
    u = [level_magnitude(2 * j - 1, 2e3, 0.6) for j in range(1, 6)]
    for j in range(4):
        assert u[j] * (1 + d) / (1 - d) == pytest.approx(u[j + 1])
    assert d == pytest.approx(0.25)
    assert u[0] == 2e3


@settings(max_examples=100, deadline=None)
@given(rhos, umins)
def test_rising_ramp_is_a_monotone_staircase(rho, u_min):
    q = HysteresisQuantizer(rho, u_min)
    ramp = np.linspace(0, 200 * u_min, 3000)
    ys = np.array([q(u) for u in ramp])
    assert np.all(np.diff(ys) >= 0)
    assert len(np.unique(ys)) > 3
    assert ys[0] == 0.0


def test_triangle_wave_shows_hysteresis():
    q = HysteresisQuantizer(0.6, 2e3)
    up = np.linspace(0, 2e4, 4001)
    down = up[::-1]
    yu = np.array([q(u) for u in up])
    yd = np.array([q(u) for u in down])
    # switching points: inputs where the output changes
    sw_up = up[1:][np.diff(yu) != 0]
    sw_down = down[1:][np.diff(yd) != 0]
    assert len(sw_up) > 3 and len(sw_down) > 3
    assert not np.allclose(np.sort(sw_up)[:3], np.sort(sw_down)[:3])
    # at the same input the output on the way down is never below, and sometimes above, the way up
    yd_at_up = yd[::-1]
    assert np.all(yd_at_up >= yu) and np.any(yd_at_up > yu)
    # the first switch up is just above u_min, the last switch down near u_min / (1 + delta)
    assert sw_up[0] == pytest.approx(2e3, rel=5e-3)
    assert sw_down[-1] <= 2e3 / (1 + q.delta) * (1 + 1e-3)


@given(rhos, umins, st.floats(-1e6, 1e6, allow_nan=False), st.integers(1, 20))
def test_constant_input_holds_output(rho, u_min, u, n):
    q = HysteresisQuantizer(rho, u_min)
    y0 = q(u)
    ev = q.events
    assert all(q(u) == y0 for _ in range(n))
    assert q.events == ev


@settings(max_examples=100, deadline=None)
@given(rhos, umins, inputs)
def test_odd_symmetry_for_mirrored_histories(rho, u_min, us):
    a, b = HysteresisQuantizer(rho, u_min), HysteresisQuantizer(rho, u_min)
    for u in us:
        assert a(u) == -b(-u)


@given(rhos, umins, inputs)
def test_reset_restores_initial_state(rho, u_min, us):
    q, fresh = HysteresisQuantizer(rho, u_min), HysteresisQuantizer(rho, u_min)
    for u in us:
        q(u)
    q.reset()
    assert q.code == 0 and q.events == 0
    assert [q(u) for u in us] == [fresh(u) for u in us]


@given(st.floats(1.0, 1e7), st.floats(-1e9, 1e9, allow_nan=False))
def test_saturation_bound(u_M, u):
    s = Saturation(u_M)
    assert abs(s(u)) <= u_M
    if abs(u) <= u_M:
        assert s(u) == u


def test_quantizer_rejects_nan():
    with pytest.raises(ValueError, match="finite"):
        HysteresisQuantizer()(math.nan)


def test_fault_schedules_take_effect_at_the_right_step():
    f = Fault(
        u_h=0.5,
        u_f=10.0,
        u_h_schedule=FaultSchedule.onset(1.2),
        u_f_schedule=FaultSchedule.intermittent(period=1.0, on_time=0.25, start=0.5),
    )
    dt = 0.06
    for k in range(60):
        t = k * dt
        uh = 0.5 if t >= 1.2 else 1.0
        uf = 10.0 if t >= 0.5 and (t - 0.5) % 1.0 < 0.25 else 0.0
        assert f(1000.0, t) == pytest.approx(uh * 1000.0 + uf)
    w = Fault(u_h=0.0, u_f=0.0, u_h_schedule=FaultSchedule(windows=((1.0, 2.0), (3.0, 3.5))))
    assert [w(1.0, t) for t in (0.9, 1.0, 1.99, 2.0, 3.2, 3.5)] == [1.0, 0.0, 0.0, 1.0, 0.0, 1.0]


def test_sign_change_takes_effect_at_flip_time():
    g = UnknownGain(omega=-2.0, flip_time=0.3)
    assert g(1.0, 0.24) == -2.0 and g(1.0, 0.3) == 2.0 and g(1.0, 10.0) == 2.0


def test_chain_batches_and_counts():
    p = ActuatorParams(u_M=1e5, u_h=0.7, u_f=100.0, omega=(1.0, -1.0, 2.0))
    chain = ActuatorChain(p, n_envs=2)
    cmd = np.array([[5e5, 5e3, -3e3], [0.0, 1e3, 2.5e3]])
    force = chain.step(cmd, 0.0)
    q = HysteresisQuantizer(p.rho, p.u_min)
    expect0 = np.array(
        [
            0.7 * q(1e5) + 100.0,
            -(0.7 * HysteresisQuantizer()(5e3) + 100.0),
            2.0 * (0.7 * HysteresisQuantizer()(-3e3) + 100.0),
        ]
    )
    np.testing.assert_allclose(force[0], expect0)
    assert chain.saturated.tolist() == [[1, 0, 0], [0, 0, 0]]
    assert chain.events.tolist() == [[1, 1, 1], [0, 0, 1]]
    np.testing.assert_allclose(chain.last[0, 0], cmd[0])  # commanded
    assert chain.last[0, 1, 0] == 1e5  # saturated
    chain.step(cmd, 0.06)
    assert chain.events.tolist() == [[1, 1, 1], [0, 0, 1]]  # constant input: no new event
    chain.reset()
    assert chain.events.sum() == 0
    with pytest.raises(ValueError, match="finite"):
        chain.step(np.full((2, 3), np.nan), 0.0)
