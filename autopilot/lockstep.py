"""The autopilot's control ticks as one compiled loop, socket I/O included.

Per datagram from the plant, as ``autopilot.sitl.AutopilotProcess`` does it in Python: the
sample is read (``link.fastcodec.decode_sample``: ODOMETRY for the truth, HIL_SENSOR for the
filter and for ground stations), a repeated stamp answered from the cache, the filter run
(``autopilot.sensing.sense_and_estimate``), the tick controlled and answered
(``autopilot.tick.control_and_answer``) and the answer sent (``link.csocket``). The same kernels
in the same order: the flight is bit for bit the one of the Python loop.

The loop hands back to Python (``autopilot.sitl``), with the datagram, whatever it does not
do itself: a datagram that is not a plain sample (HIL_GPS, a HEARTBEAT, anything invalid) or
a tick past the reference table it was given. At a tick the commander is to be asked at
(every ``commander_every``-th) it pauses, the tick read and filtered, while Python asks the
commander, then goes on with that tick. It returns when nothing arrived within ``spin_ns``,
at the wall time ``until_ns`` (the ground stations are due) or, while it waits, as soon as
one of the sockets ``wake_on`` (``link.csocket.poll_set``: the ground stations') has a
datagram: on a held clock the plant sends nothing while the test talks to the vehicle, and
its requests are answered at once. Datagrams from other senders are counted here, as
``link.mavlink.UdpEndpoint`` counts them.
"""

from __future__ import annotations

import numpy as np

from autopilot.control.layout import O_PITCH_SP, O_ROLL_SP
from autopilot.sensing import sense_and_estimate
from autopilot.tick import ACTUATORS_CRC, ACTUATORS_ID, control_and_answer
from link.csocket import (EAGAIN, address_of, monotonic_ns, poll_set, readable, receive,
                          same_sender, send, sockaddr, yield_cpu)
from link.hotpath import decode_sample
from link.hil_sensors import W_GPS_NEW
from link.jit import kernel

# why a run ended
DONE, IDLE, HANDED_BACK, DUE, WOKEN, COMMANDER = range(6)
RUN_TICKS = 250  # ticks a compiled run serves at most: a stop is seen within one
# counters (int64), added to by each run
C_TICKS, C_REPEATS, C_FOREIGN, C_HEARD = range(4)
N_COUNTERS = 4


@kernel
def serve_ticks(max_ticks: int, fd: int, peer: np.ndarray, spin_ns: int, until_ns: int,
                wake_on: np.ndarray, rx: np.ndarray, sender: np.ndarray, sender_len: np.ndarray,
                counters: np.ndarray, first_foreign: np.ndarray, tick_us: int,
                use_filter: bool, read_sensors: bool, table: np.ndarray, table_first: int,
                commanded: np.ndarray, commanded_at_us: int, commander_every: int,
                position_control: bool, armed: bool, kind: int, gains: np.ndarray,
                model: np.ndarray, outer_every: int, last_outer: np.ndarray,
                outer_state: np.ndarray, u: np.ndarray, command: np.ndarray,
                failure_table: np.ndarray, failures: np.ndarray, failures_possible: bool,
                flown: np.ndarray, packet: np.ndarray, head: np.ndarray, controls: np.ndarray,
                mode: np.ndarray, seq: np.ndarray, system_id: int, component_id: int,
                answered: np.ndarray, cache: np.ndarray, odometry: np.ndarray, fresh: np.ndarray,
                wire: np.ndarray, decoded: np.ndarray, origin: np.ndarray,
                ekf_inputs: np.ndarray, ekf_params: np.ndarray, ekf_memory: np.ndarray,
                estimate: np.ndarray, estimator_status: np.ndarray, sensor_stamp: np.ndarray,
                compute_ns: np.ndarray, arrival_ns: np.ndarray, log_t_us: np.ndarray,
                log_odometry: np.ndarray, log_reference: np.ndarray,
                log_attitude: np.ndarray, log_u: np.ndarray, log_command: np.ndarray,
                clock: np.ndarray, first: int, paused: np.ndarray) -> tuple[int, int, int]:
    """Serve the plant for up to ``max_ticks`` control ticks, counting from ``first``; (ticks
    controlled so far, reason, length of the datagram handed back in ``rx``).

    At a commander's tick the loop returns ``COMMANDER`` with the tick read and filtered, and
    its stamp and arrival (ns) in ``paused`` (2 int64): the caller asks its commander (with
    ``odometry``), then calls again with the new ``commanded`` and the same ``paused``, ticks
    as ``first``, and that tick is controlled and answered first (``paused[0]`` < 0: none).

    ``odometry`` (1, 13): what was flown last (the truth, or the filter's estimate; ``fresh``
    (13,) is scratch for a datagram's ODOMETRY until it is found plain);
    ``answered`` (2 int64): the stamp of the cached answer and its length in ``cache``;
    ``table`` (m, 18): the reference of ticks ``table_first`` on (a reference flight), or no
    rows: ``commanded`` (18,), given at ``commanded_at_us``, is carried on between the
    commander's ticks. Per controlled tick: ``compute_ns`` (arrival to send), ``arrival_ns``,
    and the log rows when the log arrays have rows. ``clock``: 2 int64 of scratch.
    """
    logging = log_t_us.shape[0] > 0
    ticks = first
    spin_from = monotonic_ns(clock)
    while ticks < max_ticks:
        if paused[0] >= 0:  # the commander has been asked: control its tick
            stamp, arrived = paused[0], paused[1]
            paused[0] = -1
        else:
            got = receive(fd, rx, sender, sender_len)
            if got < 0:
                now = monotonic_ns(clock)
                if got != -EAGAIN or now - spin_from > spin_ns:
                    return ticks, IDLE, 0
                if now > until_ns:
                    return ticks, DUE, 0
                if readable(wake_on):
                    return ticks, WOKEN, 0
                yield_cpu()
                continue
            arrived = monotonic_ns(clock)
            if not same_sender(sender, peer):
                counters[C_FOREIGN] += 1
                if first_foreign[0] == 0:
                    first_foreign[:] = sender
                continue
            plain, stamp = decode_sample(rx[:got], not use_filter, use_filter or read_sensors,
                                         fresh, decoded)
            if not plain:
                return ticks, HANDED_BACK, got
            counters[C_HEARD] += 1
            if stamp == answered[0]:  # a resent tick: the cached answer
                send(fd, cache, answered[1], peer)
                counters[C_REPEATS] += 1
                spin_from = monotonic_ns(clock)
                continue
            tick = stamp // tick_us
            if table.shape[0] > 0 and not 0 <= tick - table_first < table.shape[0]:
                return ticks, HANDED_BACK, got
            if use_filter or read_sensors:
                wire[0, :W_GPS_NEW] = decoded[:W_GPS_NEW]
                wire[0, W_GPS_NEW] = 0.0
                sensor_stamp[0] = stamp
            if use_filter:
                sense_and_estimate(tick, stamp / 1e6, wire, origin, failure_table, failures,
                                   ekf_inputs, ekf_params, ekf_memory, estimate,
                                   estimator_status)
                odometry[0, :] = estimate[0]
            else:
                odometry[0, :] = fresh
            if table.shape[0] == 0 and tick % commander_every == 0:
                paused[0], paused[1] = stamp, arrived
                return ticks, COMMANDER, 0
        tick = stamp // tick_us
        row = tick - table_first
        head[0], head[1] = stamp, 1
        if table.shape[0] > 0:
            reference, ahead_s = table[row], 0.0
        else:
            reference, ahead_s = commanded, (stamp - commanded_at_us) / 1e6
        end = control_and_answer(tick, odometry, reference, ahead_s, position_control, kind,
                                 gains, model, outer_every, last_outer, outer_state, u, command,
                                 failure_table, failures[0], failures_possible, armed, flown,
                                 packet, head, controls, mode, seq[0], system_id, component_id,
                                 ACTUATORS_ID, ACTUATORS_CRC)
        seq[0] = (seq[0] + 1) % 256
        send(fd, packet, end, peer)
        cache[:end] = packet[:end]
        answered[0], answered[1] = stamp, end
        done = monotonic_ns(clock)
        compute_ns[ticks], arrival_ns[ticks] = done - arrived, arrived
        if logging:
            log_t_us[ticks] = stamp
            log_odometry[ticks] = odometry[0]
            log_reference[ticks] = flown[0]
            log_attitude[ticks] = flown[0, 9:12]
            if position_control:
                log_attitude[ticks, 0] = outer_state[0, O_ROLL_SP]
                log_attitude[ticks, 1] = outer_state[0, O_PITCH_SP]
            log_u[ticks] = u[0]
            log_command[ticks] = command[0]
        ticks += 1
        counters[C_TICKS] += 1
        spin_from = done
        if done > until_ns:
            return ticks, DUE, 0
    return ticks, DONE, 0


class CompiledLoop:
    """``serve_ticks`` for an ``autopilot.sitl.AutopilotProcess``: its buffers, and what a run
    did written back into the process (odometry, statistics, link counters, log)."""

    def __init__(self, process) -> None:
        self.process = process
        self.peer, self.peer_of = sockaddr(("127.0.0.1", 9)), None
        self.rx, self.sender = np.zeros(65536, np.uint8), np.zeros(16, np.uint8)
        self.sender_len = np.zeros(1, np.uint32)
        self.counters = np.zeros(N_COUNTERS, np.int64)
        self.first_foreign = np.zeros(16, np.uint8)
        self.no_table, self.no_filter = np.zeros((0, 18)), np.zeros(1)
        self.fresh, self.sensor_stamp = np.zeros(13), np.zeros(1, np.int64)
        self.seq, self.clock = np.zeros(1, np.int64), np.zeros(2, np.int64)
        self.wake_on = poll_set(process.wake_on)
        self.paused = np.array([-1, 0], np.int64)  # a commander's tick: its stamp, arrival
        self.compute_ns = np.zeros(RUN_TICKS, np.int64)
        self.arrival_ns = np.zeros(RUN_TICKS, np.int64)
        n = RUN_TICKS if process.log_path is not None else 0
        self.log = {"t_us": np.zeros(n, np.int64), "odometry": np.zeros((n, 13)),
                    "reference": np.zeros((n, 18)), "attitude_ref": np.zeros((n, 3)),
                    "u": np.zeros((n, 4)), "command": np.zeros((n, 4))}
        self.reason = DONE

    def serve(self, until_s: float) -> tuple[int, bytes | None]:
        """Serve ticks until the wall time ``until_s`` (monotonic, s); (valid datagrams
        heard, the datagram handed back or None). ``reason`` says why it returned."""
        p = self.process
        if self.peer_of != p.plant.peer:
            self.peer, self.peer_of = sockaddr(p.plant.peer), p.plant.peer
        odometry = np.zeros((1, 13)) if p.odometry is None else p.odometry[None].copy()
        # spinning pays only when the plant's next sample comes within the spin (a fast
        # lockstep); at real-time pace it would burn a quarter of a core for nothing
        periods = p.stats["periods_s"]
        spin_ns = int(p.spin_s * 1e9) if periods and periods[-1] <= p.spin_s else 0
        ticks = 0
        while True:
            ticks, self.reason, length = self.run(p.controller, RUN_TICKS, int(until_s * 1e9),
                                                  odometry, spin_ns, ticks)
            if self.reason != COMMANDER:
                break
            stamp, arrived_ns = self.paused
            p.ask_commander(int(stamp), odometry[0].copy(), arrived_ns * 1e-9)
        if ticks:
            p.odometry = odometry[0]
            self._count(ticks)
        counters, link = self.counters, p.plant
        p.stats["repeats"] += int(counters[C_REPEATS])
        heard = int(counters[C_HEARD])
        foreign = int(counters[C_FOREIGN])
        link.credit(heard, foreign, address_of(self.first_foreign) if foreign else None)
        counters[:] = 0
        if self.reason == IDLE:  # perhaps for an error: a refusal by the plant's port
            link.read_errors()
        return heard, (self.rx[:length].tobytes() if self.reason == HANDED_BACK else None)

    def run(self, controller, max_ticks: int, until_ns: int, odometry: np.ndarray,
            spin_ns: int = 0, first: int = 0) -> tuple[int, int, int]:
        """One call of ``serve_ticks`` with ``controller`` (the process's, or a scratch one:
        ``max_ticks`` = 0 only loads the kernel), polling ``spin_ns`` for a sample, its ticks
        counted from ``first``; its result."""
        p = self.process
        table = getattr(p.commander, "table", self.no_table)
        at, ref, position_control = p.commanded or (0, np.zeros(18), True)
        hot, link, c = p.plant.hot, p.plant, controller
        self.seq[0] = link.mav.seq
        self.sensor_stamp[0] = p.sensor_stamp_us
        log = self.log
        out = serve_ticks(
            max_ticks, link.sock.fileno(), self.peer, spin_ns, until_ns,
            self.wake_on, self.rx,
            self.sender, self.sender_len, self.counters, self.first_foreign, p.tick_us,
            p.estimator == "ekf", bool(p.ground_stations), table,
            getattr(p.commander, "first", 0), ref, at, p.commander_every, position_control,
            bool(p.commander.armed), c.kind, c.gain_matrix, c.model, c.outer_every,
            c.last_outer, c.outer_state, c.u, c.command, p.failure_table, p.failures,
            p.failures_possible, p.flown, hot.buf, hot.head, hot.controls, hot.mode, self.seq,
            link.mav.srcSystem, link.mav.srcComponent, p.answered, p.cache, odometry,
            self.fresh, p.wire, p.decoded, p.origin, p.ekf_inputs,
            self.no_filter if p.ekf_params is None else p.ekf_params, p.ekf_memory, p.estimate,
            p.estimator_status, self.sensor_stamp, self.compute_ns, self.arrival_ns,
            log["t_us"], log["odometry"], log["reference"], log["attitude_ref"], log["u"],
            log["command"], self.clock, first, self.paused)
        link.mav.seq = int(self.seq[0])
        p.sensor_stamp_us = int(self.sensor_stamp[0])
        return out

    def _count(self, ticks: int) -> None:
        """The statistics and log rows of a run that controlled ``ticks`` ticks."""
        p, stats = self.process, self.process.stats
        arrivals = self.arrival_ns[:ticks] * 1e-9
        stats["compute_s"].extend((self.compute_ns[:ticks] * 1e-9).tolist())
        if stats["ticks"]:
            stats["periods_s"].append(arrivals[0] - p.last_tick_wall)
        stats["periods_s"].extend(np.diff(arrivals).tolist())
        p.last_tick_wall = float(arrivals[-1])
        stats["ticks"] += ticks
        if p.log_path is not None:
            for key, rows in self.log.items():
                p.log[key].append(rows[:ticks].copy())
