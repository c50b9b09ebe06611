"""The plant's lockstep ticks as one compiled loop, socket I/O included.

Per tick, as ``plant.sitl.PlantProcess`` does it in Python: the state is checked as sendable,
the sensors read (``plant.sensors.suite.sense_tick``), HIL_SENSOR and ODOMETRY encoded and sent
to the autopilot (``link.csocket``), its answer polled for (``spin_ns`` at most), checked as one
valid HIL_ACTUATOR_CONTROLS for this tick, and the physics stepped with it
(``plant.integrator.step_batch``). The same kernels in the same order: the flight is bit for
bit the one of the Python loop.

The loop hands the tick back to Python (``plant.sitl``) for everything else, with the reason:
a new GPS fix (HIL_GPS is encoded by pymavlink), no answer within the spin (Python waits,
resends and reports), a datagram that is not a plain answer (Python's slow path parses and
counts it), a state to check (every 50th tick, and an unsendable one), the pace. Datagrams
from other senders are counted here, as ``link.mavlink.UdpEndpoint`` counts them.
"""

from __future__ import annotations

import math

import numpy as np

from link.csocket import (EAGAIN, address_of, monotonic_ns, receive, same_sender, send, sockaddr,
                          yield_cpu)
from link.hotpath import decode_answer, encode_sensor_datagram
from link.hil import VALID, sendable_state
from link.hil_sensors import W_FIELDS, W_GPS_NEW, W_SENSOR
from link.jit import kernel
from plant.integrator import step_batch
from plant.sensors.suite import ERROR_BLOCK, sense_tick

# why a run of ticks ended; from SENT on, the tick's sample is sent and its answer not yet in
DONE, CHECK, GPS_FIX, PACE, SENT_WAITING, SENT_OTHER = range(6)
RUN_TICKS = 50  # a compiled run ends at each multiple of it (0.1 s at 500 Hz), where the
# plant's loop looks for a stop, a diverged state and a new grant of its held clock
# counters (int64), added to by each run
C_SENT, C_ANSWERS, C_STALE, C_FOREIGN, C_HEARD = range(5)
N_COUNTERS = 5


@kernel
def lockstep_ticks(n_ticks: int, tick: int, tick_us: int, fd: int, peer: np.ndarray,
                   spin_ns: int, pace_start_ns: int, pace_ns_per_tick: float,
                   state: np.ndarray, command: np.ndarray, wind: np.ndarray,
                   last_wind: np.ndarray, params: np.ndarray, dt_s: float, ideal: bool,
                   ground_z_m: float, suite: np.ndarray, suite_params: np.ndarray,
                   errors: np.ndarray, history: np.ndarray, row: np.ndarray, work: np.ndarray,
                   buf: np.ndarray, seq: np.ndarray, system_id: int, component_id: int,
                   head: np.ndarray, sensor_floats: np.ndarray, odometry_floats: np.ndarray,
                   odometry_tail: np.ndarray, rx: np.ndarray, sender: np.ndarray,
                   sender_len: np.ndarray, answer: np.ndarray, counters: np.ndarray,
                   first_foreign: np.ndarray, round_trip_ns: np.ndarray,
                   log_state: np.ndarray, log_command: np.ndarray,
                   clock: np.ndarray) -> tuple[int, int, int]:
    """Fly up to ``n_ticks`` lockstep ticks from control tick ``tick``; (ticks flown, reason,
    length of the datagram left in ``rx`` or of the sample in ``buf``).

    One vehicle: ``state`` (1, 21), ``command`` (1, 4) the held motor commands, ``wind``
    (n_ticks * substeps, 6) the physics steps' wind, ``last_wind`` (6,) the latest sample (the
    sensors' airspeed). The sensors' ``errors`` are the block of ``ERROR_BLOCK`` rows that holds
    every tick asked for. A tick ended with GPS_FIX has its sensors read (``row``), nothing
    sent; SENT_WAITING and SENT_OTHER have the sample sent (``buf``, its length returned for
    SENT_WAITING; SENT_OTHER returns the length of the datagram in ``rx`` instead). Per flown
    tick: ``round_trip_ns`` (its wall time, ns, as ``plant.sitl`` times a tick), and
    ``log_state`` (before the step), ``log_command`` (the command flown) when they have rows. ``clock``: 2 int64 of
    scratch.
    """
    substeps = wind.shape[0] // max(n_ticks, 1)
    logging = log_state.shape[0] > 0
    for i in range(n_ticks):
        began_ns = monotonic_ns(clock)
        k = tick + i
        x = state[0]
        if i > 0 and (k % 50 == 0 or sendable_state(x) != VALID):
            return i, CHECK, 0
        sense_tick(k, x, last_wind, suite_params, suite, errors[k % ERROR_BLOCK], history, k > 0,
                   row, work)
        if row[W_GPS_NEW] != 0.0:
            return i, GPS_FIX, 0
        stamp = k * tick_us
        head[0] = stamp
        n = encode_sensor_datagram(buf, seq[0], system_id, component_id, head,
                                   row[W_SENSOR:W_SENSOR + 13], x[:13], np.int64(row[W_FIELDS]),
                                   sensor_floats, odometry_floats, odometry_tail)
        seq[0] = (seq[0] + 2) % 256
        sent_ns = monotonic_ns(clock)
        send(fd, buf, n, peer)
        counters[C_SENT] += 1
        answered = False
        while not answered:
            got = receive(fd, rx, sender, sender_len)
            if got == -EAGAIN:
                if monotonic_ns(clock) - sent_ns > spin_ns:
                    return i, SENT_WAITING, n
                yield_cpu()
                continue
            if got < 0:  # an error (a refused port): Python reads the error queue and waits
                return i, SENT_WAITING, n
            if not same_sender(sender, peer):
                counters[C_FOREIGN] += 1
                if first_foreign[0] == 0:
                    first_foreign[:] = sender
                continue
            counters[C_HEARD] += 1
            valid, answer_stamp, armed = decode_answer(rx[:got], answer)
            if not valid:
                return i, SENT_OTHER, got
            counters[C_ANSWERS] += 1
            if answer_stamp != stamp:
                counters[C_STALE] += 1
                continue
            for j in range(4):
                command[0, j] = answer[j] if armed else 0.0
            answered = True
        if logging:
            log_state[i] = x
            log_command[i] = command[0]
        steps = wind[i * substeps:(i + 1) * substeps]
        step_batch(state, command, steps, params, dt_s, ideal, ground_z_m)
        last_wind[:] = steps[substeps - 1]
        round_trip_ns[i] = monotonic_ns(clock) - began_ns
        if pace_ns_per_tick > 0.0 and monotonic_ns(clock) < pace_start_ns + math.floor(
                (k + 1) * pace_ns_per_tick):
            return i + 1, PACE, 0
    return n_ticks, DONE, 0


class CompiledLoop:
    """``lockstep_ticks`` for a ``plant.sitl.PlantProcess``: its buffers, and what a run did
    written back into the process (clock, physics, sensors, link counters, statistics, log)."""

    def __init__(self, process) -> None:
        self.process = process
        p = process
        self.peer, self.peer_of = sockaddr(("127.0.0.1", 9)), None
        self.rx, self.sender = np.zeros(65536, np.uint8), np.zeros(16, np.uint8)
        self.sender_len = np.zeros(1, np.uint32)
        self.counters = np.zeros(N_COUNTERS, np.int64)
        self.first_foreign = np.zeros(16, np.uint8)
        self.round_trip_ns = np.zeros(RUN_TICKS, np.int64)
        logged = RUN_TICKS if p.config.log_path is not None else 0
        self.log_state = np.zeros((logged, p.plant.state.shape[1]))
        self.log_command = np.zeros((logged, 4))
        self.calm = np.zeros((RUN_TICKS * p.substeps, 6))
        self.seq = np.zeros(1, np.int64)
        self.clock = np.zeros(2, np.int64)

    def fly(self, end_tick: int | None, start_s: float) -> int:
        """Fly whole ticks (up to ``end_tick``, the held clock's next hold, the next multiple
        of ``RUN_TICKS`` and the end of the sensors' error block) paced from the wall time
        ``start_s``; the ticks flown. A tick handed back half done is left in the process's
        ``handed_back`` for its ``_lockstep_tick`` to finish."""
        p = self.process
        k = p.tick
        n = min(RUN_TICKS - k % RUN_TICKS, ERROR_BLOCK - k % ERROR_BLOCK)
        if end_tick is not None:
            n = min(n, end_tick - k)
        if p.clock is not None and p.clock.until_us is not None:
            n = min(n, max(0, -(-p.clock.until_us // p.tick_us) - k))
        if n <= 0:
            return 0
        if self.peer_of != p.link.peer:  # the first autopilot, or another that took over
            self.peer, self.peer_of = sockaddr(p.link.peer), p.link.peer
        flown, reason, length = self.run(n, start_s)
        half_done = reason >= GPS_FIX and reason != PACE
        p.sensors.tick += flown + half_done
        if half_done:
            p.handed_back = (reason, self.rx[:length].tobytes() if reason == SENT_OTHER else None)
        self._count(reason, flown, k)
        return flown

    def run(self, n: int, start_s: float) -> tuple[int, int, int]:
        """One call of ``lockstep_ticks`` on the process's state (``n`` = 0 only loads the
        kernel); its result, the plant's clock, command and wind moved on."""
        p = self.process
        plant, hot, sensors, link = p.plant, p.link.hot, p.sensors, p.link
        steps = n * p.substeps
        wind = plant.wind.peek(steps) if plant.wind is not None else self.calm[:steps]
        command = np.array(p.command, dtype=float).reshape(1, 4)
        last_wind = np.array(plant.last_wind, dtype=float)
        self.seq[0] = link.mav.seq
        pace = p.config.pace or 0.0
        flown, reason, length = lockstep_ticks(
            n, p.tick, p.tick_us, link.sock.fileno(), self.peer, int(p.config.spin_s * 1e9),
            int(start_s * 1e9), p.tick_us * 1e3 / pace if pace else 0.0, plant.state, command,
            wind, last_wind, plant.params, plant.dt_s, plant.ideal, plant.ground_z_m,
            sensors.packed, sensors.params, sensors.errors_at(p.tick), sensors.history,
            sensors.out, sensors.work, hot.buf, self.seq, link.mav.srcSystem,
            link.mav.srcComponent, hot.head, hot.sensor_floats, hot.odometry_floats,
            hot.odometry_tail, self.rx, self.sender, self.sender_len, hot.out, self.counters,
            self.first_foreign, self.round_trip_ns, self.log_state, self.log_command,
            self.clock)
        link.mav.seq = int(self.seq[0])
        p.command = command[0]
        plant.last_wind = last_wind
        plant.steps += flown * p.substeps
        if plant.wind is not None:
            plant.wind.next(flown * p.substeps)
        return flown, reason, length

    def _count(self, reason: int, flown: int, first_tick: int) -> None:
        """The run's counters, statistics and log rows into the process and its link."""
        p, counters, link = self.process, self.counters, self.process.link
        link.sent += int(counters[C_SENT])
        # a sample sent and not yet answered is counted when its tick is finished
        p.stats["sensor_messages"] += int(counters[C_SENT]) - (reason >= SENT_WAITING)
        p.stats["actuator_messages"] += int(counters[C_ANSWERS])
        p.stats["stale_actuator_messages"] += int(counters[C_STALE])
        foreign = int(counters[C_FOREIGN])
        link.credit(int(counters[C_HEARD]), foreign,
                    address_of(self.first_foreign) if foreign else None)
        counters[:] = 0
        if reason == SENT_WAITING:  # perhaps for an error: a refusal by the autopilot's port
            link.read_errors()
        if flown:
            p.latencies.extend([0.0] * flown)  # lockstep, unimpaired: applied as sampled
            p.round_trips.extend((self.round_trip_ns[:flown] * 1e-9).tolist())
            if self.log_state.shape[0]:
                p.log["t_us"].append((first_tick + np.arange(flown)) * p.tick_us)
                p.log["state"].append(self.log_state[:flown].copy())
                p.log["command"].append(self.log_command[:flown].copy())
            p.tick += flown
            p.stats["ticks"] += flown
