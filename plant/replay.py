"""Open-loop replay of a recorded motor log through the plant.

This is how a user checks the model against a real flight: take the rotor speeds (or the
normalized motor commands) logged on the vehicle, feed them through the plant with no autopilot
in the loop, and compare the replayed trajectory with the logged one. Differences beyond the
sensors' noise point at the airframe parameters (mass, inertia, C_T, C_D, motor lag) or at
effects the model leaves out.

Input: a CSV file whose header is exactly one of

    t,w1,w2,w3,w4    rotor speeds Omega_1..4 in rad/s, applied directly (ideal actuator:
                     command = w / speed_max with ``actuator='ideal'``);
    t,u1,u2,u3,u4    normalized motor commands, through the ESC speed loop and the BLDC lag
                     (``actuator='esc'``); u <= 0 switches an ESC off.

``t`` is in seconds, strictly increasing, and every interval must be a whole number of physics
steps (``1 / physics_rate_hz``, to 1e-9 relative). Samples are zero-order held: the values of
row i act from t_i to t_{i+1} (the last row's values are never applied). The vehicle starts at
rest at the origin, level, heading north, rotors stopped, in calm air.

Output: a CSV file with header ``t,x,y,z,vx,vy,vz,roll,pitch,yaw,p,q,r`` (NED position in m and
velocity in m/s, ZYX Euler angles in rad, FRD body rates in rad/s), one row per input row; row i
is the state at t_i, so row 0 is the initial state. Values are written at full float precision.

Rotor order (paper eq. 6-8, FRD): 1 front, 2 right, 3 back, 4 left.

    from plant.replay import replay
    replay("flight_motors.csv", "flight_replayed.csv")
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import numpy as np

from link.config import ConfigError
from link.frames import quat_to_euler
from plant.airframe import Airframe, load_airframe
from plant.state import POS, QUAT, RATE, VEL, initial_state
from plant.vehicle import Plant

INPUT_HEADERS = {
    "w": ("t", "w1", "w2", "w3", "w4"),
    "u": ("t", "u1", "u2", "u3", "u4"),
}
OUTPUT_HEADER = ("t", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r")
STEP_TOLERANCE = 1e-9  # relative mismatch allowed between an interval and a whole number of steps

_ACCEPTED = " or ".join(",".join(h) for h in INPUT_HEADERS.values())


def _steps_per_interval(t_s: np.ndarray, physics_rate_hz: float, source: str,
                        row_name: Callable[[int], str]) -> np.ndarray:
    """Physics steps in each interval t[i] -> t[i+1]; errors name the offending row and value."""
    dt_s = 1.0 / physics_rate_hz
    steps = np.empty(len(t_s) - 1, dtype=np.int64)
    for i in range(len(t_s) - 1):
        interval = float(t_s[i + 1]) - float(t_s[i])
        if not interval > 0.0:
            raise ConfigError(
                f"{source}: {row_name(i + 1)}: t = {float(t_s[i + 1])!r} does not exceed the "
                f"previous t = {float(t_s[i])!r}; t must be strictly increasing")
        n = int(round(interval * physics_rate_hz))
        if n < 1 or abs(interval - n * dt_s) > STEP_TOLERANCE * interval:
            raise ConfigError(
                f"{source}: {row_name(i + 1)}: t = {float(t_s[i + 1])!r} is {interval!r} s "
                f"after the previous sample, not a whole number of physics steps of {dt_s!r} s "
                f"({physics_rate_hz:g} Hz, tolerance {STEP_TOLERANCE:g} relative); resample the "
                f"log or choose a physics rate that divides its sample intervals")
        steps[i] = n
    return steps


def _check_values(t_s: np.ndarray, values: np.ndarray, kind: str, source: str,
                  row_name: Callable[[int], str]) -> None:
    names = INPUT_HEADERS[kind]
    for i in range(len(t_s)):
        row = (float(t_s[i]), *(float(v) for v in values[i]))
        for name, v in zip(names, row):
            if not math.isfinite(v):
                raise ConfigError(f"{source}: {row_name(i)}: column '{name}' is {v!r}; "
                                  f"values must be finite numbers")
            if kind == "w" and name != "t" and v < 0.0:
                raise ConfigError(f"{source}: {row_name(i)}: column '{name}' is {v!r}; "
                                  f"rotor speeds must be >= 0 rad/s")


def _replay(t_s: np.ndarray, values: np.ndarray, kind: str, airframe: Airframe,
            physics_rate_hz: float, source: str, row_name: Callable[[int], str]) -> np.ndarray:
    if kind not in INPUT_HEADERS:
        raise ValueError(f"kind must be one of {', '.join(INPUT_HEADERS)}, got {kind!r}")
    if not (math.isfinite(physics_rate_hz) and physics_rate_hz > 0.0):
        raise ValueError(f"physics_rate_hz must be a positive number, got {physics_rate_hz!r}")
    t_s = np.asarray(t_s, dtype=float)
    values = np.asarray(values, dtype=float)
    if t_s.ndim != 1 or values.shape != (t_s.shape[0], 4):
        raise ValueError(f"t_s must have shape (n,) and values (n, 4); got {t_s.shape} "
                         f"and {values.shape}")
    if len(t_s) < 2:
        raise ConfigError(f"{source}: needs at least 2 samples (one interval to replay), "
                          f"got {len(t_s)}")
    _check_values(t_s, values, kind, source, row_name)
    steps = _steps_per_interval(t_s, physics_rate_hz, source, row_name)

    speed_max = airframe.motor.speed_max_rad_s
    commands = values / speed_max if kind == "w" else values
    plant = Plant(airframe, physics_rate_hz, actuator="ideal" if kind == "w" else "esc",
                  wind=None, state=initial_state())
    out = np.empty((len(t_s), len(OUTPUT_HEADER)))
    for i in range(len(t_s)):
        if i > 0:
            plant.step(commands[i - 1], int(steps[i - 1]))
        x = plant.state[0]
        out[i, 0] = t_s[i]
        out[i, 1:4] = x[POS]
        out[i, 4:7] = x[VEL]
        out[i, 7:10] = quat_to_euler(np.ascontiguousarray(x[QUAT]))
        out[i, 10:13] = x[RATE]
    return out


def replay_arrays(t_s, values, kind: str, airframe: Airframe | None = None,
                  physics_rate_hz: float = 1000.0) -> np.ndarray:
    """Replay arrays of samples; returns the output rows, shape (n, 13), columns ``OUTPUT_HEADER``.

    ``t_s``: (n,) sample times in s; ``values``: (n, 4) rotor speeds in rad/s (``kind='w'``,
    ideal actuator) or normalized motor commands (``kind='u'``, ESC and motor). Same rules and
    errors as ``replay``; rows are counted from 0.
    """
    airframe = load_airframe() if airframe is None else airframe
    return _replay(t_s, values, kind, airframe, physics_rate_hz, "<arrays>",
                   lambda i: f"sample {i}")


def _read_log(path: Path) -> tuple[np.ndarray, np.ndarray, str, list[int]]:
    """Parse the CSV: times, values (n, 4), kind, and the file line number of each row."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read motor log ({exc.strerror}); expected a CSV "
                          f"file with header {_ACCEPTED}") from exc
    lines = text.splitlines()
    numbered = [(n, line) for n, line in enumerate(lines, start=1) if line.strip()]
    if not numbered:
        raise ConfigError(f"{path}: empty file; expected a CSV header {_ACCEPTED}")
    header_line, header = numbered[0]
    names = tuple(c.strip() for c in header.lstrip("\ufeff").split(","))
    kinds = [k for k, h in INPUT_HEADERS.items() if names == h]
    if not kinds:
        raise ConfigError(f"{path}: line {header_line}: unknown header {','.join(names)!r}; "
                          f"accepted headers: {_ACCEPTED}")
    kind = kinds[0]
    rows, line_numbers = [], []
    for n, line in numbered[1:]:
        cells = line.split(",")
        if len(cells) != len(names):
            raise ConfigError(f"{path}: line {n}: {len(cells)} columns, expected {len(names)} "
                              f"({','.join(names)})")
        row = []
        for name, cell in zip(names, cells):
            try:
                row.append(float(cell))
            except ValueError:
                raise ConfigError(f"{path}: line {n}: column '{name}' is not a number: "
                                  f"{cell.strip()!r}") from None
        rows.append(row)
        line_numbers.append(n)
    data = np.array(rows, dtype=float).reshape(len(rows), len(names))
    return data[:, 0], data[:, 1:], kind, line_numbers


def replay(input_path, output_path, airframe: Airframe | str | Path | None = None,
           physics_rate_hz: float = 1000.0) -> int:
    """Replay the motor log ``input_path`` and write the trajectory CSV; returns rows written.

    ``airframe``: an ``Airframe``, a path to an airframe YAML file, or None for the ST-450.
    Bad logs raise ``link.config.ConfigError`` naming the file, the line and the value.
    """
    input_path = Path(input_path)
    if airframe is None or isinstance(airframe, (str, Path)):
        airframe = load_airframe() if airframe is None else load_airframe(airframe)
    t_s, values, kind, line_numbers = _read_log(input_path)
    out = _replay(t_s, values, kind, airframe, physics_rate_hz, str(input_path),
                  lambda i: f"line {line_numbers[i]}")
    with open(output_path, "w", newline="") as f:
        f.write(",".join(OUTPUT_HEADER) + "\n")
        for row in out:
            f.write(",".join(repr(float(v)) for v in row) + "\n")
    return len(out)
