"""Statistics of a tuning run's trials, its Markdown table and plot, and the paper comparison.

The columns are the paper's Tables 6-9: best, mean and standard deviation of the trials' best J
(sample standard deviation, MATLAB's ``std``), average computing time per trial in minutes,
and the rise time, overshoot and settling time of the best trial's gains on the loop's step.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from tuning.analysis.paper_tables import READ_GAIN_TABLES, TUNING_TABLES

AXIS_OF_LOOP = {"roll": ("roll",), "pitch": ("pitch",), "yaw": ("yaw",), "altitude": ("z",),
                "position": ("x", "y")}
PAPER_ALGO = {"ga": "ga", "mpso": "pso"}
#: Where the vehicle study's section of docs/tuning-study.md starts (it runs to the end).
VEHICLE_HEADING = "## The vehicle study: the ST-450 as built"


def picked_trial(trials: list[dict]) -> dict:
    """The trial whose gains a stage gives: the lowest validation J (when the run validates),
    then the lowest tuning J, then the first."""
    return min(trials, key=lambda t: (t.get("validation_j", 0.0), t["best_j"], t["trial"]))


def picked_x(trial: dict) -> list[float]:
    """The gains a trial gives: the candidate its validation picked, else its best."""
    return trial.get("picked_x", trial["best_x"])


def stage_statistics(trials: list[dict]) -> dict:
    """Statistics of one stage's trials (the paper's columns, plus counts of failed flights);
    the gains, step metrics and validation J are those of the picked trial."""
    j = np.array([t["best_j"] for t in trials])
    best = picked_trial(trials)
    loop = best["loop"]
    step = {axis: best["metrics"].get(axis, {}) for axis in AXIS_OF_LOOP[loop]}
    failed = {k: sum(t["statuses"][k] for t in trials) for k in ("diverged", "timeout", "crashed")}
    starts = [t["start_cost_s"] for t in trials if t.get("start_cost_s")]
    return {
        "trials": len(trials),
        "best_j": float(j.min()), "mean_j": float(j.mean()),
        "std_j": float(j.std(ddof=1)) if j.size > 1 else 0.0,
        "mean_time_min": float(np.mean([t["wall_s"] for t in trials]) / 60.0),
        "mean_evaluations": float(np.mean([t["evaluations"] for t in trials])),
        "best_trial": best["trial"], "best_gains": dict(zip(best["names"], picked_x(best))),
        "validation_j": best.get("validation_j"),
        "validation_status": best.get("validation_status"),
        "step": step, "failed": failed,
        "start_cost_s": ({"mean": float(np.average([s["mean"] for s in starts],
                                                   weights=[s["pairs"] for s in starts])),
                          "max": float(max(s["max"] for s in starts)),
                          "pairs": int(sum(s["pairs"] for s in starts))} if starts else None),
    }


def _fmt(value, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}f}"


def _step_cells(step: dict) -> list[str]:
    cells = []
    for key, digits in (("rise_time_s", 3), ("overshoot_pct", 1), ("settling_time_s", 3)):
        cells.append(" / ".join(_fmt(step[a].get(key), digits) for a in step))
    return cells


def trials_markdown(summary: dict) -> str:
    """The trial statistics of every stage as Markdown tables (``trials.md``)."""
    config = summary["config"]
    name = f"{config['controller'].upper()}-{config['algo'].upper()}"
    lines = [f"# Tuning: {name}, loop {config['loop']}, {config['trials']} trials",
             "",
             f"Seed {config['seed']}, evaluator `{config['evaluator']}`, effort weight "
             f"{config['weights']['effort']:g}, budget {config['budget'] or 'none'}.",
             "J = integral(t |e| + w U^2) dt in SI units (docs/tuning.md)"
             + (", summed over every loop" if config.get("objective") == "total" else "")
             + (f", {config['combine']} over the link conditions and scenarios"
                if len(config.get("delays_s", [0])) * len(config.get("losses", [0])) > 1
                or any("," in entry for entry in config.get("scenarios", [])) else "") + ".", ""]
    head = ("| Loop | Best J | Mean J | Std J | Avg computing time (min) | Evaluations (mean) "
            "| Rise time (s) | Overshoot % | Settling time (s) | Failed flights |")
    lines += [head, "|" + "---|" * 10]
    for stage in summary["stages"]:
        failed = stage["failed"]
        lines.append(
            f"| {stage.get('label', stage['loop'])} | {stage['best_j']:.6g} | {stage['mean_j']:.6g} "
            f"| {stage['std_j']:.3g} | {stage['mean_time_min']:.3f} "
            f"| {stage['mean_evaluations']:.0f} | " + " | ".join(_step_cells(stage["step"]))
            + f" | {failed['diverged']} diverged, {failed['timeout']} timeouts, "
              f"{failed['crashed']} crashed |")
    lines += ["", "Best gains:", ""]
    for stage in summary["stages"]:
        gains = ", ".join(f"{k} = {v:.4g}" for k, v in stage["best_gains"].items())
        source = (f"kept the gains it came in with: no trial validated better "
                  f"({stage['kept']['validation_j']:.4g})" if stage.get("kept")
                  else f"trial {stage['best_trial']}")
        lines.append(f"- {stage.get('label', stage['loop'])} ({source}): {gains}")
    starts = [s["start_cost_s"] for s in summary["stages"] if s.get("start_cost_s")]
    if starts:
        lines += ["", "SITL pair start cost: " + "; ".join(
            f"mean {s['mean'] * 1e3:.1f} ms, max {s['max'] * 1e3:.1f} ms over {s['pairs']} pairs"
            for s in starts)]
    for stage in summary["stages"]:
        if stage.get("verify"):
            evaluator = config["evaluator"]
            lines += ["", f"Top candidates of {stage['loop']} re-flown on SITL pairs:", "",
                      f"| Rank | Gains | J {evaluator} | J sitl | Relative difference | Status |",
                      "|---|---|---|---|---|---|"]
            for row in stage["verify"]:
                gains = ", ".join(f"{k} = {v:.4g}" for k, v in row["gains"].items())
                lines.append(f"| {row['rank']} | {gains} | {row[f'j_{evaluator}']:.6g} "
                             f"| {row['j_sitl']:.6g} | {row['relative_difference']:.2e} "
                             f"| {row['status']} |")
    return "\n".join(lines) + "\n"


def convergence_plot(history: list[dict], config, path: Path) -> Path:
    """Best J per generation, one line per trial, one panel per stage (log scale)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    stages = config.stages
    fig, axes = plt.subplots(1, len(stages), figsize=(4.5 * len(stages), 3.6), squeeze=False)
    for ax, (stage, loop) in zip(axes[0], enumerate(stages)):
        rows = [r for r in history if r.get("stage", stage) == stage and r["loop"] == loop]
        for trial in sorted({r["trial"] for r in rows}):
            mine = [r for r in rows if r["trial"] == trial]
            ax.plot([r["evaluations"] for r in mine], [r["best_j"] for r in mine], lw=1,
                    label=f"trial {trial}")
        ax.set_yscale("log")
        ax.set_xlabel("evaluations")
        ax.set_ylabel("best J")
        ax.set_title(f"{config.controller.upper()}-{config.algo.upper()} {config.stage_label(stage)}")
        ax.grid(True, which="both", alpha=0.3)
    if len(history) and config.trials <= 10:
        axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def report_tuning(run_dir: str | Path) -> str:
    """Our statistics beside the paper's Tables 6-9, and our best gains beside Tables 10-12."""
    run_dir = Path(run_dir)
    path = run_dir / "summary.json"
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: is {run_dir} a finished tuning run? "
                                f"(finish it with quadsitl tune --resume {run_dir})")
    summary = json.loads(path.read_text())
    config = summary["config"]
    key = f"{config['controller']}-{PAPER_ALGO[config['algo']]}"
    name = f"{config['controller'].upper()}-{config['algo'].upper()}"
    out = [f"Tuning run {run_dir}: {name}, loop {config['loop']}, {config['trials']} trials, "
           f"evaluator {config['evaluator']}",
           "J is not comparable in absolute value: the paper's weights are not given "
           "(docs/tuning.md).", ""]
    cols = f"{'':14} {'best J':>11} {'mean J':>11} {'std J':>10} {'time min':>9} " \
           f"{'rise s':>7} {'over %':>7} {'settle s':>8}"
    for stage in summary["stages"]:
        loop = stage["loop"]
        out.append(f"{loop}:")
        out.append(cols)
        step = stage["step"]
        first = step[next(iter(step))] if step else {}
        out.append(f"{'ours':14} {stage['best_j']:11.5g} {stage['mean_j']:11.5g} "
                   f"{stage['std_j']:10.3g} {stage['mean_time_min']:9.3f} "
                   f"{_fmt(first.get('rise_time_s')):>7} {_fmt(first.get('overshoot_pct'), 1):>7} "
                   f"{_fmt(first.get('settling_time_s')):>8}")
        if loop in TUNING_TABLES:
            table, rows = TUNING_TABLES[loop]
            b, m, s, t, r, o, st = rows[key]
            out.append(f"{'paper ' + table:14} {b:11.5g} {m:11.5g} {s:10.3g} {t:9.3f} "
                       f"{r:7.3f} {o:7.1f} {st:8.3f}")
        else:
            out.append(f"{'paper':14} (the paper gives no table for the position loop)")
        out.append("")
    table, gains = READ_GAIN_TABLES[config["controller"]]
    paper = gains[PAPER_ALGO[config["algo"]]]
    out.append(f"Best gains beside {table} ({name}):")
    for stage in summary["stages"]:
        for section in (("x", "y") if stage["loop"] == "position" else (stage["loop"],)):
            ours = [v for k, v in stage["best_gains"].items() if k.startswith(f"{section}.")]
            names = [k.split(".", 1)[1] for k in stage["best_gains"] if k.startswith(f"{section}.")]
            out.append(f"  {section:9} ours " + ", ".join(f"{n} {v:7.3f}" for n, v in zip(names, ours))
                       + "   paper " + ", ".join(f"{v:7.2f}" for v in paper[section]))
    out.append(f"\nBest gains file: {summary['best_gains_file']}")
    return "\n".join(out)


def replace_section(path: str | Path, heading: str, lines: list[str]) -> Path:
    """Write ``lines`` as the section of ``path`` that starts at the line ``heading`` and runs
    to the next heading of its level (or the end), keeping the rest of the file; append it
    when the file has none. Two studies write one document this way (docs/tuning-study.md:
    the paper's, ``bench/tuning_study.py``, and the vehicle's, ``bench/vehicle_study.py``)."""
    path = Path(path)
    old = path.read_text().splitlines() if path.exists() else []
    level = heading.split(" ")[0] + " "
    if heading in old:
        start = old.index(heading)
        end = next((i for i in range(start + 1, len(old)) if old[i].startswith(level)), len(old))
    else:
        start = end = len(old)
        if old and old[-1].strip():
            lines = [""] + list(lines)
    new = old[:start] + list(lines) + old[end:]
    path.write_text("\n".join(new).rstrip("\n") + "\n")
    return path
