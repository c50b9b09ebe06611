"""A tuning study: trials of GA or MPSO on one loop (or all, inner loops first), checkpointed.

A run lives in a directory (RUN_DIR)::

    run.json          the configuration (``TuneConfig``), written once
    checkpoint.json   completed trials and the running trial's optimizer state, every generation
    history.csv       one row per generation of every trial
    trials.csv        one row per finished trial (best J, gains, evaluations, time)
    trials.md         the statistics with the paper's columns (Tables 6-9)
    best-gains.yaml   the tuned gains, usable as ``--gains`` for ``fly`` and the autopilot
    convergence.png   best J per generation, one line per trial
    summary.json      everything above as one object (``quadsitl tune --json`` prints it)

Trial ``k`` of stage ``s`` is seeded with ``SeedSequence([seed, s, k])``, evaluations are
deterministic (lockstep SITL and the batch flight both are), and the optimizers checkpoint
their random state, so a run resumed after a kill (``TuningRun.resume``) ends with the same
result as an uninterrupted run of the same seed. With ``loop = "all"`` the stages are roll,
pitch, yaw, altitude, then position; each stage starts from the base gains with the best gains
of the stages before it, as the paper's procedure (inner loops first, then the outer loop).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.control.gains import Gains, gains_mapping, write_gains
from autopilot.model import load_model
from link.config import ConfigError, build
from plant.airframe import load_airframe
from tuning.analysis.tuning_report import picked_trial, picked_x
from tuning.search.config import TuneConfig
from tuning.search.evaluators import STATUSES, fly_best
from tuning.search.problem import TuningProblem
from tuning.search.validation import floored, validation_values

STATE_VERSION = 1


def trial_seed(seed: int, stage: int, trial: int) -> int:
    """The optimizer seed of trial ``trial`` of stage ``stage``."""
    return int(np.random.SeedSequence([seed, stage, trial]).generate_state(1)[0])


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serializable: {type(value).__name__}")


def _write_json(path: Path, data: Any) -> None:
    """Write atomically: a kill mid-write leaves the previous file intact."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, default=_jsonable, indent=1))
    os.replace(tmp, path)


HISTORY_COLUMNS = ("stage", "loop", "trial", "generation", "evaluations", "best_j", "mean_j",
                   "failed", "wall_s")


def _distinct_best(archive: list, keep: int) -> list:
    """The ``keep`` lowest-J entries [J, x] of ``archive``, each x once (a GA's elite and a
    swarm's unmoved particles are flown again every generation)."""
    out, seen = [], set()
    for j, x in sorted(archive, key=lambda a: a[0]):
        if tuple(x) not in seen:
            seen.add(tuple(x))
            out.append([j, x])
    return out[:keep]


def _offered(trial: dict, top: int) -> list[tuple[float, ...]]:
    """The candidates a trial offers to the validation: its best, then its archive's next
    best, ``top`` distinct ones at most."""
    first = [[-math.inf, trial["best_x"]]]
    return [tuple(x) for _, x in _distinct_best(first + trial["archive"], top)]


def validated(offered: list[list[tuple[float, ...]]], most: int) -> list[list[tuple[float, ...]]]:
    """Of each trial's offered candidates (best first), those the validation flies: every
    trial's best, then the trials' second best in trial order, and so on, while fewer than
    ``most`` distinct candidates are taken (0: all). A trial's value is its best among
    them, so a cap never leaves a trial without one, and with one trial it takes the first
    ``most``."""
    taken: set[tuple[float, ...]] = {xs[0] for xs in offered}
    out = [[xs[0]] for xs in offered]
    for rank in range(1, max((len(xs) for xs in offered), default=0)):
        for xs, kept in zip(offered, out):
            if rank < len(xs) and (not most or len(taken) < most or xs[rank] in taken):
                kept.append(xs[rank])
                taken.add(xs[rank])
    return out


class TuningRun:
    """A tuning study in ``run_dir``; ``run(executor)`` runs (or finishes) it."""

    def __init__(self, run_dir: Path, config: TuneConfig, state: dict) -> None:
        self.run_dir = Path(run_dir)
        self.config = config
        self.state = state
        self.model = load_model(config.model)
        self.base, self.airframe = config.base_gains(self.model), load_airframe(config.airframe)
        self.start = config.start_gains()

    @classmethod
    def create(cls, run_dir: str | Path, config: TuneConfig) -> "TuningRun":
        run_dir = Path(run_dir)
        if (run_dir / "checkpoint.json").exists():
            raise ConfigError(f"{run_dir} already holds a tuning run; continue it with "
                              f"'quadsitl tune --resume {run_dir}' or choose another --out")
        run = cls(run_dir, config, {"version": STATE_VERSION, "completed": [], "current": None,
                                    "history": []})  # fails early on a bad gain file
        run_dir.mkdir(parents=True, exist_ok=True)
        _write_json(run_dir / "run.json", dataclasses.asdict(config))
        run.save()
        return run

    @classmethod
    def resume(cls, run_dir: str | Path) -> "TuningRun":
        run_dir = Path(run_dir)
        for name in ("run.json", "checkpoint.json"):
            if not (run_dir / name).exists():
                raise ConfigError(f"{run_dir}: no {name}; not a tuning run directory")
        config = build(TuneConfig, json.loads((run_dir / "run.json").read_text()),
                       source=str(run_dir / "run.json"))
        state = json.loads((run_dir / "checkpoint.json").read_text())
        if state.get("version") != STATE_VERSION:
            raise ConfigError(f"{run_dir / 'checkpoint.json'}: unsupported version "
                              f"{state.get('version')!r} (expected {STATE_VERSION})")
        return cls(run_dir, config, state)

    # -- state ---------------------------------------------------------------------------
    def save(self) -> None:
        _write_json(self.run_dir / "checkpoint.json", self.state)
        with open(self.run_dir / "history.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, HISTORY_COLUMNS)
            writer.writeheader()
            writer.writerows(self.state["history"])

    @property
    def done(self) -> bool:
        return len(self.state["completed"]) == len(self.config.stages) * self.config.trials

    def stage_problem(self, stage: int) -> TuningProblem:
        """The problem of stage ``stage``: the base gains with the earlier stages' best gains."""
        base = self.base
        for earlier in range(stage):
            problem = self.config.problem(base, self.config.stages[earlier], self.airframe,
                                          self.model)
            base = problem.gains(np.array(self.stage_x(earlier)))
        return self.config.problem(base, self.config.stages[stage], self.airframe, self.model)

    def trials_of(self, stage: int) -> list[dict]:
        return [t for t in self.state["completed"] if t["stage"] == stage]

    def best_trial(self, stage: int) -> dict:
        """The trial whose gains the stage gives (``picked_trial``)."""
        return picked_trial(self.trials_of(stage))

    def best_gains(self) -> Gains:
        """The base gains with every stage's best gains applied."""
        last = len(self.config.stages) - 1
        return self.stage_problem(last).gains(np.array(self.stage_x(last)))

    def stage_x(self, stage: int) -> list[float]:
        """The gains stage ``stage`` gives: its picked trial's, or the gains it came in with
        when the validation found those better than every trial's (``kept``)."""
        kept = self.state.get("kept", {}).get(str(stage))
        return kept["x"] if kept else picked_x(self.best_trial(stage))

    # -- running -------------------------------------------------------------------------
    def run(self, executor, progress: bool = True) -> dict:
        """Run every remaining trial on ``executor``; the summary (also written to RUN_DIR)."""
        from tqdm import tqdm
        tqdm.monitor_interval = 0  # no monitor thread: workers fork pairs
        config = self.config
        # each trial's slot on the bar is its largest number of generations
        slots = []
        for stage in range(len(config.stages)):
            n = self.config.problem(self.base, config.stages[stage], self.airframe,
                                    self.model).n_vars
            slots.append(config.optimizer(np.zeros(n), np.ones(n), 0).max_iterations + 1)
        with tqdm(total=sum(slots) * config.trials, disable=not progress, unit="gen",
                  dynamic_ncols=True, leave=True) as bar:
            bar.update(sum(slots[t["stage"]] for t in self.state["completed"]))
            for stage, loop in enumerate(config.stages):
                for trial in range(config.trials):
                    if any(t["trial"] == trial for t in self.trials_of(stage)):
                        continue
                    done_gens = self._run_trial(stage, trial, executor, bar)
                    bar.update(max(0, slots[stage] - done_gens))
                if config.validate:
                    self._validate(stage, executor)
        return self.finish(executor)

    def _validate(self, stage: int, executor) -> None:
        """Validate the ``validate_top`` best candidates of each trial of ``stage`` (each
        distinct one once; ``validate_max`` of them at most, ``validated``); a trial's value
        is its best candidate's, whose gains it then gives (``picked_x``), ranked under the
        ``validate_floor_pct`` bound when the run has one (``floored``). The gains the loop
        came in with fly too: when they validate better
        than every trial, the stage keeps them (``kept``), so that a stage never makes the
        full tracks worse. Checkpointed in the trials and the state."""
        trials = self.trials_of(stage)
        if all("validation_j" in t for t in trials):
            return
        config = self.config
        problem = config.validation_problem(self.stage_problem(stage).base, config.stages[stage],
                                            self.airframe, self.model)
        offered = validated([_offered(t, config.validate_top) for t in trials],
                            config.validate_max)
        incoming = tuple(problem.base_candidate().tolist())  # what the loop flew before
        distinct = sorted({x for xs in offered for x in xs} | {incoming})
        t0 = time.perf_counter()
        combined, failed = validation_values(problem, np.array(distinct), config.validate_links,
                                             config.seed, executor, config.evaluator,
                                             config.timeout_s)
        worst_cell = None
        if config.validate_floor_pct:
            worst_cell = executor.evaluate(config.floor_problem(problem), np.array(distinct),
                                           config.evaluator, config.timeout_s).objective
            combined = floored(combined, failed, worst_cell, config.validate_floor_pct)
        wall = (time.perf_counter() - t0) / len(trials)
        for t, xs in zip(trials, offered):
            i = min((distinct.index(x) for x in xs), key=lambda i: (combined[i], distinct[i]))
            t["validation_j"] = float(combined[i])
            t["validation_status"] = "ok" if not failed[i] else "failed"
            t["validation_wall_s"] = wall
            t["picked_x"] = list(distinct[i])
            if worst_cell is not None:
                t["validation_floor_goodness_pct"] = 100.0 - float(worst_cell[i])
        i = distinct.index(incoming)
        if combined[i] < min(t["validation_j"] for t in trials):
            self.state.setdefault("kept", {})[str(stage)] = {
                "x": list(incoming), "validation_j": float(combined[i])}
        self.save()

    def _run_trial(self, stage: int, trial: int, executor, bar) -> int:
        config = self.config
        problem = self.stage_problem(stage)
        current = self.state["current"]
        if current and current["stage"] == stage and current["trial"] == trial:
            opt = config.restore(current["optimizer"])
            bar.update(len(current["history"]))
        else:
            seed = trial_seed(config.seed, stage, trial)
            current = {"stage": stage, "trial": trial, "seed": seed, "history": [],
                       "wall_s": 0.0, "archive": [], "statuses": dict.fromkeys(STATUSES, 0),
                       "start_s": [], "messages": []}
            if stage >= len(config.stages) // config.passes:  # a later pass: from the latest
                initial = problem.base_candidate()
            else:
                initial = None if self.start is None else problem.candidate_of(self.start)
            opt = config.optimizer(*problem.bounds, seed, initial)
        keep = max(1, config.verify_top, config.validate_top)
        while not opt.done:
            t0 = time.perf_counter()
            candidates = opt.ask()
            evaluation = executor.evaluate(problem, candidates, config.evaluator, config.timeout_s)
            opt.tell(evaluation.objective)
            if config.budget and not opt.done and opt.evaluations + len(candidates) > config.budget:
                opt.done, opt.stop_reason = True, "budget"
            wall = time.perf_counter() - t0
            current["wall_s"] += wall
            for s in evaluation.status:
                current["statuses"][s] += 1
            current["start_s"] += [s for s in evaluation.start_s.tolist() if math.isfinite(s)]
            for message in evaluation.messages[:max(0, 5 - len(current["messages"]))]:
                current["messages"].append(message)
                bar.write(f"quadsitl tune: {message}", file=sys.stderr)
            ok = ~evaluation.failed
            archive = current["archive"] + [[float(j), x.tolist()] for j, x, good in
                                            zip(evaluation.objective, candidates, ok) if good]
            current["archive"] = _distinct_best(archive, keep)
            values = evaluation.objective[ok]
            row = {"stage": stage, "loop": config.stages[stage], "trial": trial,
                   "generation": opt.iteration,
                   "evaluations": opt.evaluations, "best_j": float(opt.best_f),
                   "mean_j": float(values.mean()) if values.size else math.nan,
                   "failed": int((~ok).sum()), "wall_s": wall}
            current["history"].append(row)
            current["optimizer"] = opt.state()
            self.state["current"] = current
            self.save()
            bar.update(1)
            bar.set_postfix_str(f"{config.stage_label(stage)} trial {trial + 1}/{config.trials} "
                                f"gen {row['generation']} best J {opt.best_f:.4g} "
                                f"{len(candidates) / max(wall, 1e-9):.0f} eval/s")
        metrics = executor.call(fly_best, problem, opt.best_x, config.evaluator, config.timeout_s)
        starts = np.array(current["start_s"])
        record = {"stage": stage, "loop": config.stages[stage],
                  "label": config.stage_label(stage), "trial": trial,
                  "seed": current["seed"], "best_j": float(opt.best_f),
                  "best_x": opt.best_x.tolist(), "names": problem.names,
                  "evaluations": opt.evaluations, "generations": opt.iteration,
                  "stop_reason": opt.stop_reason, "wall_s": current["wall_s"],
                  "statuses": current["statuses"], "metrics": metrics,
                  "failures": current["messages"],
                  "archive": current["archive"],
                  "start_cost_s": ({"mean": float(starts.mean()), "p50": float(np.median(starts)),
                                    "max": float(starts.max()), "pairs": int(starts.size)}
                                   if starts.size else None)}
        self.state["completed"].append(record)
        self.state["history"] += current["history"]
        self.state["current"] = None
        self.save()
        return len(current["history"])

    # -- results -------------------------------------------------------------------------
    def finish(self, executor=None) -> dict:
        """Write best-gains.yaml, trials.csv, trials.md, convergence.png and summary.json."""
        from tuning.analysis.tuning_report import convergence_plot, stage_statistics, trials_markdown
        config = self.config
        best = self.best_gains()
        header = (f"Tuned by quadsitl tune: {config.controller} {config.algo}, loop {config.loop}, "
                  f"{config.trials} trials, seed {config.seed}, evaluator {config.evaluator}\n"
                  f"Made by (rerunning it gives this file): {config.command()}")
        write_gains(dataclasses.replace(best, source=f"quadsitl tune {config.algo} {config.loop}"),
                    self.run_dir / "best-gains.yaml", header)
        stages = []
        for stage, loop in enumerate(config.stages):
            entry = {"loop": loop, "label": config.stage_label(stage),
                     **stage_statistics(self.trials_of(stage))}
            kept = self.state.get("kept", {}).get(str(stage))
            if kept:
                entry["kept"] = kept
                entry["best_gains"] = dict(zip(self.trials_of(stage)[0]["names"], kept["x"]))
            if config.verify_top and executor is not None:
                entry["verify"] = self._verify(stage, executor)
            stages.append(entry)
        summary = {"config": dataclasses.asdict(config), "run_dir": str(self.run_dir),
                   "stages": stages, "best_gains": gains_mapping(best),
                   "best_gains_file": str(self.run_dir / "best-gains.yaml"),
                   "trials": self.state["completed"]}
        self._write_trials_csv()
        (self.run_dir / "trials.md").write_text(trials_markdown(summary))
        convergence_plot(self.state["history"], config, self.run_dir / "convergence.png")
        _write_json(self.run_dir / "summary.json", summary)
        return summary

    def _verify(self, stage: int, executor) -> list[dict]:
        """The ``verify_top`` best candidates of the stage, re-flown on SITL pairs."""
        problem = self.stage_problem(stage)
        pool = sorted((a for t in self.trials_of(stage) for a in t["archive"]), key=lambda a: a[0])
        top = pool[:self.config.verify_top]
        if not top:
            return []
        evaluation = executor.evaluate(problem, np.array([x for _, x in top]), "sitl",
                                       self.config.timeout_s)
        return [{"rank": i + 1, "gains": dict(zip(problem.names, x)),
                 f"j_{self.config.evaluator}": j, "j_sitl": float(js), "status": status,
                 "relative_difference": (float(js) - j) / j if j else math.nan}
                for i, ((j, x), js, status) in enumerate(zip(top, evaluation.objective,
                                                             evaluation.status))]

    def _write_trials_csv(self) -> None:
        with open(self.run_dir / "trials.csv", "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["loop", "trial", "seed", "best_j", "gains", "evaluations",
                             "generations", "stop_reason", "wall_s", "failed"])
            for t in self.state["completed"]:
                gains = " ".join(f"{n}={v:.6g}" for n, v in zip(t["names"], picked_x(t)))
                failed = sum(v for k, v in t["statuses"].items() if k != "ok")
                writer.writerow([t["loop"], t["trial"], t["seed"], repr(t["best_j"]), gains,
                                 t["evaluations"], t["generations"], t["stop_reason"],
                                 f"{t['wall_s']:.3f}", failed])
