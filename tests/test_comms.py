"""The acoustic links' statistics against their configuration (issue 25: rate, latency, loss, age).

Why the checks are independent: the network is driven with states that are the send time itself, so
each delivered packet says when it left; the loss fraction is compared with the configured
probability (a binomial bound), each packet's delay with latency + airtime + distance/c, the packet
rate with rate_hz, and the mean age a receiver sees with the renewal-theory closed form
L + T(1 + p)/(2(1 − p)) (`comms.expected_mean_age`'s formula, derived in its docstring).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uuvtransport.config.schema import ScenarioError, comms_airtime_s, load_scenario
from uuvtransport.sensing.comms import AcousticNetwork, expected_mean_age


def _run(rate=0.5, latency=1.0, loss=0.2, airtime=0.256, T=2000.0, dt=0.01, positions=None, seed=1):
    net = AcousticNetwork(5, 4, rate, latency, loss, airtime, np.random.default_rng(seed))
    net.reset(0.0, np.zeros((5, 1)))
    ages, delays = [], []
    last = net.stamp.copy()
    for k in range(1, int(T / dt) + 1):
        t = k * dt
        net.step(t, np.full((5, 1), t), positions)
        changed = net.stamp != last
        for j, i in zip(*np.nonzero(changed), strict=True):
            delays.append(t - net.stamp[j, i])  # arrival (to the tick) − send
        last = net.stamp.copy()
        if t > 20.0:
            ages.append(net.age(t)[0, 1:].copy())
    return net, np.array(ages), np.array(delays)


def test_loss_rate_and_packet_rate():
    p = 0.2
    net, _, _ = _run(loss=p, T=1000.0, dt=0.05)
    pairs = net.stats.lost + net.stats.delivered + len(net._flight)
    assert abs(net.stats.lost / pairs - p) < 4 * math.sqrt(p * (1 - p) / pairs)
    assert abs(net.stats.sent / 5 - 0.5 * 1000.0) <= 5  # each sender once a frame


def test_delay_is_latency_plus_airtime_plus_travel():
    pos = np.array([[0, 0, 0], [3, 0, 0], [0, 4, 0], [0, 0, 5], [100, 0, 0]], dtype=float)
    net, _, delays = _run(T=40.0, dt=0.001, positions=pos)
    base = 1.0 + 0.256
    travel = {np.linalg.norm(pos[i] - pos[j]) / 1500.0 for i in range(5) for j in range(4) if i != j}
    # every delay is the base plus one of the links' travel times, to within a tick
    for d in delays:
        assert min(abs(d - base - tr) for tr in travel) <= 0.0011, d


@pytest.mark.parametrize(("latency", "loss"), [(1.0, 0.2), (0.5, 0.0), (2.0, 0.5)])
def test_mean_age_matches_the_renewal_closed_form(latency, loss):
    _, ages, _ = _run(latency=latency, loss=loss, T=1200.0, dt=0.025, seed=3)
    expected = expected_mean_age(latency + 0.256, 0.5, loss)
    assert abs(ages.mean() - expected) < 0.04 * expected, (ages.mean(), expected)


def test_a_receiver_never_replaces_news_with_older_news_and_knows_itself_now():
    net, ages, _ = _run(T=200.0, dt=0.05)
    assert (net.age(200.0)[np.arange(4), np.arange(4)] == 0.0).all()
    assert (ages >= 1.256 - 1e-9).all()  # nothing fresher than its delay


def test_an_over_subscribed_frame_is_refused():
    c = load_scenario("single_lift").comms
    limit = 1.0 / (5 * comms_airtime_s(c))
    load_scenario("single_lift", {"comms.enabled": True, "comms.rate_hz": 0.99 * limit})
    with pytest.raises(ScenarioError, match=r"comms.rate_hz: expected at most 0.781 Hz"):
        load_scenario("single_lift", {"comms.enabled": True, "comms.rate_hz": 1.01 * limit})
