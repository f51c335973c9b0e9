"""The WEC control competition's criterion against a hand computation on a short synthetic record."""

import math

import numpy as np
import pytest

from oswec_ros.control.wecccomp import criterion, electrical_power, final_score


def test_criterion_by_hand():
    # 20 steps: 15 absorbing 10 kW, 5 supplying 4 kW; pitch 0..0.19 rad; torque 1..20 kN m
    absorbed = np.array([1e4] * 15 + [-4e3] * 5)
    pitch, torque = 0.01 * np.arange(20), 1e3 * np.arange(1, 21)
    c = criterion(absorbed, pitch, torque, stroke_limit=0.5, torque_limit=4e4, efficiency=0.8)
    pe = np.array([8e3] * 15 + [-5e3] * 5)                    # 0.8 x absorbed, supplied / 0.8
    p, pa = pe.mean(), np.abs(pe).mean()                      # 4750 W, 7250 W
    x95, f95 = 0.1805, 19050.0                               # numpy's linear 95th percentiles
    assert (p, pa) == (4750.0, 7250.0)
    assert (c.electrical_power, c.mean_abs_power) == pytest.approx((p, pa), rel=1e-15)
    assert (c.pitch_p95, c.torque_p95) == pytest.approx((x95, f95), rel=1e-12)
    expected = p / (2 + x95 / 0.5 + f95 / 4e4 - p / pa)
    assert c.value == pytest.approx(expected, rel=1e-12) and c.value == pytest.approx(2176.8, abs=0.1)


def test_a_passive_pto_inside_its_limits_scores_its_electrical_power():
    c = criterion(np.full(100, 5e3), np.full(100, 1e-9), np.full(100, 1e-6), stroke_limit=1.0, torque_limit=1e9)
    assert c.denominator == pytest.approx(1.0) and c.value == pytest.approx(0.7 * 5e3)


def test_reactive_power_and_limits_cost_score():
    absorbed = np.array([2e4, -1e4] * 50)
    base = criterion(absorbed, np.zeros(100), np.zeros(100), stroke_limit=1.0, torque_limit=1.0)
    full = criterion(absorbed, np.ones(100), np.ones(100), stroke_limit=1.0, torque_limit=1.0)
    assert full.denominator == pytest.approx(base.denominator + 2)
    assert base.value < criterion(np.full(100, 5e3), np.zeros(100), np.zeros(100), stroke_limit=1.0,
                                  torque_limit=1.0).value * 10  # net 5 kW absorbed either way
    assert final_score([base.value, full.value]) == pytest.approx((base.value + full.value) / 2)


@pytest.mark.parametrize("kwargs, message", [
    ({"stroke_limit": math.inf, "torque_limit": 1.0}, "finite limits"),
    ({"stroke_limit": 1.0, "torque_limit": 0.0}, "finite limits"),
])
def test_the_criterion_needs_limits(kwargs, message):
    with pytest.raises(ValueError, match=message):
        criterion(np.ones(3), np.ones(3), np.ones(3), **kwargs)


def test_efficiency_is_checked():
    with pytest.raises(ValueError, match="efficiency"):
        electrical_power(np.ones(2), 1.5)
    with pytest.raises(ValueError, match="no sea"):
        final_score([])
