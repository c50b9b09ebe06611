"""The six ESC presets on helix-esc and triangle-esc: goodness on the truth and on the filter,
and where the filter's flights lose it.

    python bench/ekf_tracks.py [--sensors sitl] [--ekf sitl] [--presets ...] [--scenarios ...]
                               [--seed 0] [--detail]

Per preset and track: goodness % x/y/z flown on the truth (``--estimator truth``, ideal sensors)
and flown on the filter (``--sensors``, ``--estimator ekf --ekf``), both scored on the truth.
With ``--detail``, per axis of the filter's flight, RMS of: the tracking error the score sees
(reference - truth), the estimate's error (estimate - truth), split into its mean, its slow part
(a 2 s moving average, lag and correlated error) and its fast part (the rest, noise passed to
the controller), and the controller's own error on what it believes (reference - estimate).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from autopilot.control.gains import load_gains
from autopilot.estimation.params import load_ekf_params
from plant.sensors.profile import load_sensors
from tuning.analysis.scoring import score
from tuning.flights.inprocess import simulate
from tuning.flights.setup import FlightSetup
from tuning.flights.template import warm_template
from tuning.scenarios import load_scenario

PRESETS = ("pd-esc-ga", "pd-esc-pso", "smc-esc-ga", "smc-esc-pso", "bsc-esc-ga", "bsc-esc-pso")
SCENARIOS = ("helix-esc", "triangle-esc")


def _smooth(x: np.ndarray, n: int) -> np.ndarray:
    kernel = np.ones(n) / n
    return np.convolve(np.pad(x, (n // 2, n - 1 - n // 2), mode="edge"), kernel, mode="valid")


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x ** 2)))


def detail(log, axis: int, window: int) -> dict[str, float]:
    ref, truth, est = log.reference[:, axis], log.odometry[:, 0, axis], log.estimate[:, 0, axis]
    e = est - truth
    slow = _smooth(e, window)
    return {"track": _rms(ref - truth), "est": _rms(e), "mean": float(e.mean()),
            "slow": _rms(slow), "fast": _rms(e - slow), "ctrl": _rms(ref - est)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sensors", default="sitl")
    p.add_argument("--ekf", default="sitl", help="the filter's tuning (name or file)")
    p.add_argument("--presets", nargs="+", default=PRESETS)
    p.add_argument("--scenarios", nargs="+", default=SCENARIOS)
    p.add_argument("--seed", type=int, default=0, help="sensor seed")
    p.add_argument("--no-truth", action="store_true", help="skip the flights on the truth")
    p.add_argument("--detail", action="store_true")
    args = p.parse_args()
    warm_template()
    began = time.perf_counter()
    sensors, ekf = load_sensors(args.sensors), load_ekf_params(args.ekf)
    print(f"goodness % x/y/z: truth | ekf {args.ekf} on {args.sensors} (sensor seed {args.seed})")
    worst = {"min": 100.0, "gap": 0.0}
    for scenario in args.scenarios:
        for preset in args.presets:
            base = FlightSetup.of(load_scenario(scenario), load_gains(preset))
            flown = dataclasses.replace(base, estimator="ekf", sensors=sensors, ekf=ekf,
                                        sensor_seed=args.seed)
            cells, scores = [], []
            for setup in ((flown,) if args.no_truth else (base, flown)):
                log = simulate(setup)
                s = score(log)
                scores.append([s.metrics[a].goodness_pct for a in "xyz"])
                cells.append("/".join(f"{g:6.2f}" for g in scores[-1]))
            line = f"  {scenario:<13}{preset:<12}" + " | ".join(cells)
            worst["min"] = min(worst["min"], min(scores[-1]))
            if not args.no_truth:
                gap = max(t - f for t, f in zip(*scores))
                worst["gap"] = max(worst["gap"], gap)
                line += f"  (gap {gap:.2f})"
            print(line, flush=True)
            if args.detail:
                window = round(2.0 / float(log.t_s[1] - log.t_s[0]))
                for i, a in enumerate("xyz"):
                    d = detail(log, i, window)
                    print(f"      {a}: track {d['track']:.4f}  est-truth {d['est']:.4f} (mean "
                          f"{d['mean']:+.4f}, slow {d['slow']:.4f}, fast {d['fast']:.4f})  "
                          f"ref-est {d['ctrl']:.4f}")
    print(f"lowest goodness on the filter {worst['min']:.3f} %"
          + ("" if args.no_truth else f", largest loss to the truth {worst['gap']:.2f} points"))
    print(f"({time.perf_counter() - began:.0f} s)")


if __name__ == "__main__":
    main()
