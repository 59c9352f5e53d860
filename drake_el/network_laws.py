"""The network's math, apart from Drake: links, packet draws, the packet log
and its metrics (docs/modelling-choices.md, "The network").

Agents are numbered 0 (the leader) and 1..N (the followers). A link
(sender, receiver) exists when the receiver weighs the sender in eq. (7) in
some graph of the schedule: a_ij > 0 (sender j) or b_i > 0 (the leader).
"""

import functools
import math
from dataclasses import dataclass

import numpy as np

# Packet fates in the log.
DELIVERED = 0  # arrived within the run and was newer than what the receiver held
LOST = 1
IN_FLIGHT = 2  # due after the end of the run
STALE = 3  # arrived after a packet sent later (out of order): not held

DRAW_BLOCK = 256  # packets drawn at once per link


def links(graphs: list[tuple[list, list]]) -> list[tuple[int, int]]:
    """The links (sender, receiver) of the union of ``graphs`` ((adjacency,
    pinning) pairs), ordered by receiver, then sender (leader last)."""
    A = np.max([np.asarray(a, dtype=float) for a, _ in graphs], axis=0)
    b = np.max([np.asarray(p, dtype=float) for _, p in graphs], axis=0)
    out = []
    for i in range(A.shape[0]):
        out += [(j + 1, i + 1) for j in range(A.shape[1]) if A[i, j] > 0]
        if b[i] > 0:
            out.append((0, i + 1))
    return out


def in_links(all_links: list[tuple[int, int]], receiver: int) -> list[int]:
    """The indices in ``all_links`` of the links into ``receiver`` (1-based)."""
    return [k for k, (_, r) in enumerate(all_links) if r == receiver]


def view_weights(
    adjacency: list, pinning: list, all_links: list[tuple[int, int]], receiver: int
) -> np.ndarray:
    """The weights (a_ij, or b_i for the leader) of the links into
    ``receiver`` in one graph, in the order of :func:`in_links`."""
    A = np.asarray(adjacency, dtype=float)
    b = np.asarray(pinning, dtype=float)
    i = receiver - 1
    return np.array(
        [
            b[i] if s == 0 else A[i, s - 1]
            for s, _ in (all_links[k] for k in in_links(all_links, receiver))
        ]
    )


def view_matrix(weights: np.ndarray, n: int) -> np.ndarray:
    """The map from a receiver's view [x_i; y_1; ...; y_K] (x = [q; v], y_k
    the held state of its k-th in-link) to [x_i1r; x_i2r] of eq. (7):
    sum_k w_k (x_i - y_k)."""
    row = np.concatenate(([np.sum(weights)], -np.asarray(weights, dtype=float)))
    return np.kron(row, np.eye(2 * n))


@functools.lru_cache(maxsize=4096)
def _block(seed: int, link: int, block: int) -> tuple[np.ndarray, np.ndarray]:
    # A pure function of its arguments (the cache only saves the draws):
    # numpy's SeedSequence and PCG64 give the same numbers on any machine.
    rng = np.random.default_rng([seed, link, block])
    u = rng.random((2, DRAW_BLOCK))
    u.setflags(write=False)
    return u[0], u[1]


def packet_draw(
    seed: int, link: int, packet: int, delay: float, delay_max: float | None, loss: float
) -> tuple[float, bool]:
    """(the delay, whether it is lost) of packet number ``packet`` (0, 1, ...
    in its sender's order) on link number ``link``: uniform in [delay,
    delay_max] (``delay`` when delay_max is None), lost with probability
    ``loss``."""
    u_delay, u_loss = _block(int(seed), int(link), int(packet) // DRAW_BLOCK)
    k = int(packet) % DRAW_BLOCK
    d = (
        float(delay)
        if delay_max is None
        else float(delay) + (float(delay_max) - float(delay)) * float(u_delay[k])
    )
    return d, bool(u_loss[k] < loss)


def arrivals_on_grid(period: float, delay: float, delay_max: float | None) -> bool:
    """Whether every packet sent on the grid k * period arrives on it: a
    constant delay of a whole number of periods (0 included)."""
    if delay_max is not None and delay_max != delay:
        return False
    steps = delay / period
    return abs(steps - round(steps)) <= 1e-9 * max(1.0, steps)


def phase_at(t: float, starts: list[float], period: float) -> int:
    """The index of the phase in force at ``t``: the last start <= t (within
    the cycle when ``period`` > 0)."""
    if period > 0:
        t = t - period * np.floor(t / period)
    k = int(np.searchsorted(np.asarray(starts), t, side="right")) - 1
    return max(k, 0)


PACKET_ARRAYS = ("sender", "receiver", "send_time", "delivery_time", "fate")


@dataclass
class PacketLog:
    """Every packet of a run, one entry per packet and link: sender and
    receiver (0 the leader), send time, delay drawn, delivery time (NaN when
    lost) and fate (DELIVERED, LOST, IN_FLIGHT or STALE)."""

    sender: np.ndarray
    receiver: np.ndarray
    send_time: np.ndarray
    delivery_time: np.ndarray
    fate: np.ndarray

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in PACKET_ARRAYS}


def packet_draws(
    seed: int, link: int, count: int, delay: float, delay_max: float | None, loss: float
) -> tuple[np.ndarray, np.ndarray]:
    """(delays, lost) of packets 0 .. count - 1 of a link: the draws of
    :func:`packet_draw`, as arrays."""
    blocks = [_block(int(seed), int(link), b) for b in range(-(-int(count) // DRAW_BLOCK))]
    if not blocks:
        return np.zeros(0), np.zeros(0, dtype=bool)
    u_delay = np.concatenate([b[0] for b in blocks])[:count]
    u_loss = np.concatenate([b[1] for b in blocks])[:count]
    if delay_max is None:
        delays = np.full(count, float(delay))
    else:
        delays = float(delay) + (float(delay_max) - float(delay)) * u_delay
    return delays, u_loss < loss


def packet_log(
    send_times: dict[int, np.ndarray],
    all_links: list[tuple[int, int]],
    t_end: float,
    *,
    seed: int,
    delay: float,
    delay_max: float | None,
    loss: float,
) -> PacketLog:
    """The fate of every packet sent at ``send_times[sender]`` (in order) on
    each link, for a run that ended at ``t_end``."""
    parts = []
    for link, (s, r) in enumerate(all_links):
        sent = np.asarray(send_times.get(s, []), dtype=float)
        delays, lost = packet_draws(seed, link, sent.size, delay, delay_max, loss)
        arrival = sent + delays
        fate = np.where(lost, LOST, np.where(arrival > t_end, IN_FLIGHT, DELIVERED)).astype(np.int8)
        # Out of order: a packet that arrives after (or with) one sent later is stale.
        arrived = np.flatnonzero(fate == DELIVERED)
        order = arrived[np.lexsort((sent[arrived], arrival[arrived]))]
        if order.size:
            newest_before = np.maximum.accumulate(np.concatenate(([-np.inf], sent[order][:-1])))
            fate[order[sent[order] <= newest_before]] = STALE
        parts.append(
            (
                np.full(sent.size, s, dtype=np.int32),
                np.full(sent.size, r, dtype=np.int32),
                sent,
                np.where(lost, np.nan, arrival),
                fate,
            )
        )
    columns = list(zip(*parts)) if parts else [[np.zeros(0)]] * 5
    return PacketLog(
        sender=np.concatenate(columns[0]).astype(np.int32),
        receiver=np.concatenate(columns[1]).astype(np.int32),
        send_time=np.concatenate(columns[2]).astype(float),
        delivery_time=np.concatenate(columns[3]).astype(float),
        fate=np.concatenate(columns[4]).astype(np.int8),
    )


def held_send_times(log: PacketLog, sender: int, receiver: int, times: np.ndarray) -> np.ndarray:
    """The send time of the packet the receiver holds from ``sender`` at each
    of ``times`` (the newest by send time among those arrived; NaN before
    the first)."""
    keep = (log.sender == sender) & (log.receiver == receiver) & (log.fate == DELIVERED)
    arrival, sent = log.delivery_time[keep], log.send_time[keep]
    order = np.argsort(arrival, kind="stable")
    arrival, sent = arrival[order], np.maximum.accumulate(sent[order]) if len(sent) else sent
    k = np.searchsorted(arrival, times, side="right") - 1
    out = np.full(len(times), np.nan)
    out[k >= 0] = sent[k[k >= 0]]
    return out


def held_ages(
    log: PacketLog, all_links: list[tuple[int, int]], times: np.ndarray
) -> tuple[float, float]:
    """(mean, max) over the links and ``times`` of the age t - (send time of
    the held packet); NaN when nothing was ever held."""
    ages = [np.asarray(times) - held_send_times(log, s, r, np.asarray(times)) for s, r in all_links]
    ages = np.concatenate(ages) if ages else np.array([])
    ages = ages[np.isfinite(ages)]
    if not len(ages):
        return float("nan"), float("nan")
    return float(np.mean(ages)), float(np.max(ages))


def consensus_time(times: np.ndarray, error: np.ndarray, tolerance: float) -> float | None:
    """The first time after which ``error`` stays at or below ``tolerance``
    (None when it does not at the end)."""
    times, error = np.asarray(times), np.asarray(error)
    if not len(error) or not error[-1] <= tolerance:
        return None
    above = np.nonzero(~(error <= tolerance))[0]
    return float(times[0] if not len(above) else times[above[-1] + 1])


# -- the receivers' buffers (used in place on the Network system's state)
# A buffer holds, per link, slots [send time, arrival time, x (2 n values)];
# a free slot has arrival +inf.
ARRIVAL_SLACK = 1e-9  # periods: an arrival this close before t has arrived


def buffer_capacity(period: float, delay_max: float, horizon: float) -> int:
    """Slots per link: the packets one link can have in flight (sent every
    ``period``, arriving within ``delay_max``; none kept past ``horizon``)."""
    return int(np.ceil(min(delay_max, horizon) / period)) + 2


def put_packet(slots: np.ndarray, send_time: float, arrival: float, x: np.ndarray) -> None:
    """Stores a packet in a free slot of one link's ``slots`` (C, 2 + 2n);
    with none free, in place of the one sent first (it can no longer be
    the newest)."""
    free = np.nonzero(np.isinf(slots[:, 1]))[0]
    k = free[0] if len(free) else int(np.argmin(slots[:, 0]))
    slots[k, 0] = send_time
    slots[k, 1] = arrival
    slots[k, 2:] = x


def newest_arrived(slots: np.ndarray, held_send: float, t: float, slack: float) -> int:
    """The slot of the newest packet (by send time) arrived by ``t`` and
    newer than the held one's ``held_send``; -1 when none."""
    arrived = slots[:, 1] <= t + slack
    if not arrived.any():
        return -1
    sends = np.where(arrived, slots[:, 0], -np.inf)
    k = int(np.argmax(sends))
    return k if sends[k] > held_send else -1


def take_arrived(slots: np.ndarray, t: float, slack: float) -> None:
    """Frees the slots of the packets arrived by ``t``."""
    arrived = slots[:, 1] <= t + slack
    slots[arrived, 0] = -np.inf
    slots[arrived, 1] = np.inf


def network_metrics(log: PacketLog, all_links: list, times: np.ndarray, num_followers: int) -> dict:
    """The numbers of summary.json's ``network`` section: transmissions per
    follower (and the leader's), packets by fate, and the mean and largest
    age of the held neighbour information over ``times`` (every link;
    None when nothing was ever held)."""

    def sent(agent):
        return int(np.unique(log.send_time[log.sender == agent]).size)

    mean_age, max_age = held_ages(log, all_links, np.asarray(times, dtype=float))
    return {
        "transmissions_per_follower": [sent(j) for j in range(1, num_followers + 1)],
        "leader_transmissions": sent(0),
        "packets": int(log.fate.size),
        "packets_lost": int(np.sum(log.fate == LOST)),
        "packets_stale": int(np.sum(log.fate == STALE)),
        "packets_in_flight": int(np.sum(log.fate == IN_FLIGHT)),
        "mean_held_age": None if not np.isfinite(mean_age) else mean_age,
        "max_held_age": None if not np.isfinite(max_age) else max_age,
    }


def network_mux_matrix(
    graph: tuple[list, list], all_links: list, num_followers: int, n: int, *, ideal: bool
) -> np.ndarray:
    """The map to [x_11r; x_12r; x_21r; ...] (eq. (7), follower by
    follower) from [x_1; ...; x_N; r_1; ...; r_N] (r_i: the held states of
    the links into follower i, :func:`in_links` order), or with ``ideal``
    from the senders' current states [x_1; ...; x_N; q_0; v_0], for one
    graph (adjacency, pinning)."""
    N, two_n = num_followers, 2 * n
    adjacency, pinning = graph
    orders = [in_links(all_links, i) for i in range(1, N + 1)]
    K = sum(len(o) for o in orders)
    M = np.zeros((two_n * N, two_n * (N + K)))
    col = two_n * N
    for i in range(1, N + 1):
        block = view_matrix(view_weights(adjacency, pinning, all_links, i), n)
        rows = slice(two_n * (i - 1), two_n * i)
        M[rows, two_n * (i - 1) : two_n * i] += block[:, :two_n]
        width = two_n * len(orders[i - 1])
        M[rows, col : col + width] = block[:, two_n:]
        col += width
    if not ideal:
        return M
    # r = S [x_1; ...; x_N; x_0]: each link's sender's current state.
    S = np.zeros((two_n * (N + K), two_n * (N + 1)))
    S[: two_n * N, : two_n * N] = np.eye(two_n * N)
    slot = N
    for order in orders:
        for k in order:
            s = all_links[k][0]
            src = N if s == 0 else s - 1
            S[two_n * slot : two_n * (slot + 1), two_n * src : two_n * (src + 1)] = np.eye(two_n)
            slot += 1
    return M @ S


MAX_OUTBOX = 1000  # events of one follower between two samples, at most


def outbox_size(
    sample_period: float,
    periodic: bool,
    min_interval: float,
    period: float,
    zeno_events: int,
    zeno_window: float,
) -> int:
    """``transmit: events``: the most events of one follower that can fall
    between two of the network's samples (in a half-open interval of
    ``sample_period``), hence the samples its controller keeps for the
    network. Events are at least ``min_interval`` apart (and ``period`` when
    ``periodic``: the trigger is checked only every period), less the blackout's rounding margin;
    Zeno detection (``zeno_events`` within ``zeno_window`` stop the run)
    bounds them when that spacing does not."""
    spacing = float(min_interval)
    if periodic:
        spacing = max(spacing, float(period))
    spacing *= 1.0 - 1e-6  # the blackout may end up to 1e-9 periods early
    bounds = []
    if spacing > 0:
        bounds.append(math.ceil(float(sample_period) / spacing))
    if (int(zeno_events) - 1) * spacing < float(zeno_window):  # Zeno detection can fire
        bounds.append(math.ceil(float(sample_period) / float(zeno_window)) * (int(zeno_events) - 1))
    return max(1, min(bounds))
