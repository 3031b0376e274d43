"""Acoustic links between the vehicles: a TDMA broadcast with a rate, a delay, packet loss and packet size.

Plain numpy. `AcousticNetwork` carries one state vector per sender (the vehicles' estimates and the
surface station's track of the payload) to every vehicle: each sender has its own slot in a TDMA
frame of 1/rate_hz s, so no two packets collide; a packet sent at t reaches each other vehicle at
t + latency_s + airtime + distance/sound speed, or is lost (independently per receiver, probability
`loss`). Each receiver keeps the last packet it got from each sender and when that was sent; the age
of what it knows is now − that time.

    net = AcousticNetwork(n_senders=5, n_receivers=4, rate_hz=0.5, latency_s=1.0, loss=0.1,
                          airtime_s=0.256, rng=np.random.default_rng(1))
    net.reset(t0=0.0, states=initial)           # every vehicle starts knowing the initial layout
    net.step(t, states, positions)              # at each control tick
    known, stamp = net.view(i)                  # (n_senders, d) and (n_senders,) s
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["AcousticNetwork", "LinkStats", "expected_mean_age"]


def expected_mean_age(latency_s: float, rate_hz: float, loss: float) -> float:
    """The mean age, s, of a receiver's last packet from one sender, seen at a random time.

    Packets are sent every T = 1/rate_hz s and each arrives (after `latency_s`) with probability 1 − p.
    The gaps between arrivals are k·T with k geometric, E[k] = 1/(1 − p), E[k²] = (1 + p)/(1 − p)², so
    the time since the last arrival, seen at a random time, has mean E[X²]/(2E[X]) = T(1 + p)/(2(1 − p))
    (renewal theory: the mean of the age of a renewal process); the age adds the latency.
    """
    T = 1.0 / rate_hz
    return latency_s + T * (1.0 + loss) / (2.0 * (1.0 - loss))


@dataclass
class LinkStats:
    """Packet counts of a network so far (per sender-receiver link, summed).

    Attributes:
        sent: packets sent (each reaches every other receiver or is lost on its way to it).
        delivered: packet-receiver pairs that arrived.
        lost: packet-receiver pairs that were lost.
    """

    sent: int = 0
    delivered: int = 0
    lost: int = 0
    per_link_lost: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int64))


class AcousticNetwork:
    """One broadcast channel shared by `n_senders` in TDMA slots; `n_receivers` keep what they last got.

    Sender i < n_receivers is receiver i itself (a vehicle does not send to itself); the senders past
    them (the surface station) only send.

    Args:
        n_senders: the vehicles, then any station.
        n_receivers: the vehicles (the first n_receivers senders).
        rate_hz: packets per second from each sender; sender i's slot starts at (k + i/n_senders)/rate_hz.
        latency_s: processing and queueing delay of a packet, s.
        loss: probability that a packet is lost on its way to one receiver.
        airtime_s: the packet's time on the channel (8·bytes/bit rate), s: it arrives after it is whole.
        rng: the generator of the losses.
        sound_speed_m_s: for the travel time over the distance between sender and receiver.
    """

    def __init__(
        self,
        n_senders: int,
        n_receivers: int,
        rate_hz: float,
        latency_s: float,
        loss: float,
        airtime_s: float,
        rng: np.random.Generator,
        sound_speed_m_s: float = 1500.0,
    ) -> None:
        self.n_tx, self.n_rx = n_senders, n_receivers
        self.rate_hz = rate_hz
        self.period = 1.0 / rate_hz
        self.latency_s = latency_s
        self.loss = loss
        self.airtime_s = airtime_s
        self.sound_speed = sound_speed_m_s
        self.rng = rng
        self._offsets = np.arange(n_senders) * self.period / n_senders

    def reset(self, t0: float, states: np.ndarray, rng: np.random.Generator | None = None) -> None:
        """Every receiver starts knowing `states` (n_senders, d) as of t0 (the deployment's layout)."""
        if rng is not None:
            self.rng = rng
        states = np.asarray(states, dtype=float)
        self.known = np.broadcast_to(states, (self.n_rx,) + states.shape).copy()  # (n_rx, n_tx, d)
        self.stamp = np.full((self.n_rx, self.n_tx), float(t0))
        self._next_slot = np.zeros(self.n_tx, dtype=np.int64)  # index k of each sender's next slot
        # in flight: arrival time, sender, receiver, send time, state
        self._flight: list[tuple[float, int, int, float, np.ndarray]] = []
        self.stats = LinkStats(per_link_lost=np.zeros((self.n_tx, self.n_rx), dtype=np.int64))

    def step(self, t: float, states: np.ndarray, positions: np.ndarray | None = None) -> None:
        """Send what is due by time t (s) and deliver what has arrived by then.

        Args:
            t: now, s (non-decreasing).
            states: (n_senders, d) what each sender knows now: a slot due since the last call sends this.
            positions: (n_senders, 3) m, for the travel time between sender and receiver (None: 0).
        """
        rng = self.rng
        for i in range(self.n_tx):
            slot = self._next_slot[i] * self.period + self._offsets[i]
            if slot > t + 1e-12:
                continue
            # the slot came since the last call: the packet goes now, with what is known now (a slot
            # shorter than a call's interval sends once)
            self._next_slot[i] = int(math.floor((t + 1e-12 - self._offsets[i]) / self.period)) + 1
            self.stats.sent += 1
            lost = rng.random(self.n_rx) < self.loss
            for j in range(self.n_rx):
                if j == i:
                    continue
                if lost[j]:
                    self.stats.lost += 1
                    self.stats.per_link_lost[i, j] += 1
                    continue
                travel = 0.0
                if positions is not None:
                    travel = float(np.linalg.norm(positions[i] - positions[j])) / self.sound_speed
                arrival = t + self.latency_s + self.airtime_s + travel
                self._flight.append((arrival, i, j, t, np.array(states[i], dtype=float)))
        if self._flight:
            keep = []
            for item in self._flight:
                arrival, i, j, sent, state = item
                if arrival <= t + 1e-12:
                    if sent >= self.stamp[j, i]:  # never replace news with older news
                        self.known[j, i] = state
                        self.stamp[j, i] = sent
                    self.stats.delivered += 1
                else:
                    keep.append(item)
            self._flight = keep

    def view(self, receiver: int) -> tuple[np.ndarray, np.ndarray]:
        """What `receiver` knows: (n_senders, d) the last states it got, (n_senders,) when they were sent."""
        return self.known[receiver], self.stamp[receiver]

    def age(self, t: float) -> np.ndarray:
        """(n_receivers, n_senders) s: how old each receiver's news of each sender is at t (0 for itself)."""
        a = t - self.stamp
        a[np.arange(self.n_rx), np.arange(self.n_rx)] = 0.0
        return a

    @property
    def frame_load(self) -> float:
        """The share of a TDMA frame the packets fill (n_senders · rate · airtime; at most 1)."""
        return self.n_tx * self.rate_hz * self.airtime_s
