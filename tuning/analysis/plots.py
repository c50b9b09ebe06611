"""Figures of flown scenarios, in the manner of the paper's Figures 7-20.

* Step and up-down-up scenarios (``StepsReference``, Figures 7-14): the commanded axis against
  its reference over time (angles in degrees, altitude as height = -z in metres), the virtual
  inputs U1 [N] (left axis) and U2..U4 [N m] (right axis), and the normalized motor commands.
* Trajectory scenarios (helix, curved triangle, Figures 15-20): the 3-D path (x, y, height)
  against the reference, and per-axis panels x, y, height against the reference with the
  paper's tracking measures (MSE, NRMSE, goodness of fit, eqs. 59-61), and the tracking error.

``flight_figure`` / ``flights_figure`` build a :class:`matplotlib.figure.Figure` (no pyplot, no
global backend state: each figure gets its own Agg canvas), ``plot_flight`` / ``plot_flights``
save it. The output format follows the file suffix (PNG when there is none).

Frames: NED earth frame (x north, y east, z down), so the plots show height = -z.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from autopilot.control.layout import R_EUL, R_POS
from autopilot.references import STEP_AXES, StepsReference
from link.frames import euler_from_quats
from tuning.analysis.axes3d import set_equal_3d
from tuning.analysis.metrics import step_metrics, tracking_metrics
from tuning.flights.log import FlightLog

__all__ = [
    "STEP_LABELS",
    "flight_figure",
    "flight_label",
    "flights_figure",
    "plot_flight",
    "plot_flights",
    "save_figure",
    "step_series",
]

#: y-axis label of the response panel of each step axis.
STEP_LABELS = {"roll": "roll [deg]", "pitch": "pitch [deg]", "yaw": "yaw [deg]",
               "altitude": "height [m]"}
#: virtual input driving each step axis (index into ``FlightLog.u``) and its label.
_DRIVING_INPUT = {"roll": (1, "U2 = tau_phi [N m]"), "pitch": (2, "U3 = tau_theta [N m]"),
                  "yaw": (3, "U4 = tau_psi [N m]"), "altitude": (0, "U1 = thrust [N]")}
_U_NAMES = ("U1 (thrust)", "U2 (tau_phi)", "U3 (tau_theta)", "U4 (tau_psi)")
_NED_NOTE = "NED frame (x north, y east, z down): height = -z."
_REF_STYLE = dict(color="black", linestyle="--", linewidth=1.4, label="reference", zorder=3)
_DPI = 120
# overlapping motors (symmetric manoeuvres) stay distinguishable
_MOTOR_STYLES = ("-", "--", "-.", ":")


# ---------------------------------------------------------------------------
# Data extraction
# ---------------------------------------------------------------------------


def _finite(a: np.ndarray) -> np.ndarray:
    """Non-finite samples (a diverged flight) as NaN, which matplotlib leaves as gaps."""
    a = np.asarray(a, dtype=float)
    return np.where(np.isfinite(a), a, np.nan)


def _check_vehicle(log: FlightLog, vehicle: int) -> None:
    n = log.odometry.shape[1]
    if not -n <= vehicle < n:
        raise IndexError(f"vehicle {vehicle} out of range: the log has {n} vehicle(s)")


def step_series(log: FlightLog, vehicle: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t [s], flown, reference) of a step scenario's axis in plot units.

    Angles in degrees (yaw unwrapped), altitude as height = -z in metres.
    """
    ref = log.scenario.reference
    if not isinstance(ref, StepsReference):
        raise TypeError(f"scenario {log.scenario.name!r} is not a step scenario")
    _check_vehicle(log, vehicle)
    if ref.axis == "altitude":
        flown = -log.odometry[:, vehicle, R_POS + 2]
        target = -log.reference[:, R_POS + 2]
    else:
        i = STEP_AXES.index(ref.axis)
        angle = euler_from_quats(log.odometry[:, vehicle, 6:10])[:, i]
        if ref.axis == "yaw":
            ok = np.isfinite(angle)
            angle[ok] = np.unwrap(angle[ok])
        flown = np.degrees(angle)
        target = np.degrees(log.reference[:, R_EUL + i])
    return log.t_s, _finite(flown), np.asarray(target, dtype=float)


def _positions(log: FlightLog, vehicle: int) -> tuple[np.ndarray, np.ndarray]:
    """Flown and reference (x, y, height) in m, shape (n, 3) each."""
    _check_vehicle(log, vehicle)
    flown = _finite(log.odometry[:, vehicle, R_POS:R_POS + 3]) * np.array([1.0, 1.0, -1.0])
    ref = np.asarray(log.reference[:, R_POS:R_POS + 3], dtype=float) * np.array([1.0, 1.0, -1.0])
    return flown, ref


def flight_label(log: FlightLog) -> str:
    """Legend label of a flight: "CONTROLLER gains_name" (e.g. "PD pd-ga")."""
    return f"{log.controller.upper()} {log.gains_name}".strip()


def _title(log: FlightLog) -> str:
    gains = f", gains {log.gains_name}" if log.gains_name else ""
    return f"{log.scenario.name}: {log.controller.upper()} controller{gains}"


def _caption(log: FlightLog, *, ned: bool, vehicle: int | None = None) -> str:
    s = log.scenario
    wind = "calm" if s.wind.calm else (f"mean force {tuple(s.wind.mean_force_n)} N, gusts "
                                       f"{s.wind.gust_force_std_n} N / "
                                       f"{s.wind.gust_moment_std_nm} N m (1 sigma)")
    parts = [s.description] if s.description else []
    parts.append(f"Actuator: {s.actuator}; wind: {wind}; seed {s.seed}.")
    if vehicle is not None and log.odometry.shape[1] > 1:
        parts.append(f"Vehicle {vehicle} of {log.odometry.shape[1]}.")
    if ned:
        parts.append(_NED_NOTE)
    return "\n".join(parts)


def _new_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _fmt(value: float, spec: str, unit: str = "") -> str:
    return "n/a" if not np.isfinite(value) else format(value, spec) + unit


# ---------------------------------------------------------------------------
# Step scenarios (Figures 7-14)
# ---------------------------------------------------------------------------


def _step_metrics_text(ref: StepsReference, t: np.ndarray, flown: np.ndarray) -> str:
    """Rise time, overshoot and settling time of a single step from zero, else ''."""
    if len(ref.times_s) != 1 or ref.values[0] == 0 or not np.all(np.isfinite(flown)):
        return ""
    mask = t >= ref.times_s[0]
    if mask.sum() < 2:
        return ""
    m = step_metrics(t[mask], flown[mask], 0.0, float(ref.values[0]))
    return (f"rise {_fmt(m.rise_time_s, '.3f', ' s')}, overshoot "
            f"{_fmt(m.overshoot_pct, '.1f', ' %')}, settling (2 %) "
            f"{_fmt(m.settling_time_s, '.3f', ' s')}")


def _step_figure(log: FlightLog, vehicle: int) -> Figure:
    ref = log.scenario.reference
    t, flown, target = step_series(log, vehicle)
    fig = _new_figure(9.0, 9.0)
    ax_resp, ax_u, ax_cmd = fig.subplots(3, 1, sharex=True)

    ax_resp.plot(t, target, drawstyle="steps-post", **_REF_STYLE)
    ax_resp.plot(t, flown, color="C0", linewidth=1.6, label="flown")
    ax_resp.set_ylabel(STEP_LABELS[ref.axis])
    ax_resp.legend(loc="best")
    metrics = _step_metrics_text(ref, t, flown)
    ax_resp.set_title(f"{ref.axis} response" + (f"  ({metrics})" if metrics else ""),
                      fontsize=10)

    u = _finite(log.u[:, vehicle, :])
    lines = ax_u.plot(t, u[:, 0], color="C0", linewidth=1.4, label=_U_NAMES[0])
    ax_u.set_ylabel("U1 thrust [N]", color="C0")
    ax_u.tick_params(axis="y", colors="C0")
    ax_tau = ax_u.twinx()
    for j in range(1, 4):
        lines += ax_tau.plot(t, u[:, j], color=f"C{j}", linewidth=1.1, label=_U_NAMES[j])
    ax_tau.set_ylabel("U2, U3, U4 torques [N m]")
    ax_u.legend(lines, [ln.get_label() for ln in lines], loc="best", fontsize=8, ncol=2)
    ax_u.set_title("virtual inputs (after saturation)", fontsize=10)

    cmd = _finite(log.command[:, vehicle, :])
    for j in range(4):
        ax_cmd.plot(t, cmd[:, j], color=f"C{j}", linewidth=1.6 - 0.25 * j,
                    linestyle=_MOTOR_STYLES[j], label=f"motor {j + 1}")
    ax_cmd.set_ylabel("motor command\nOmega/Omega_max [-]")
    ax_cmd.set_xlabel("time [s]")
    ax_cmd.legend(loc="best", fontsize=8, ncol=4)
    ax_cmd.set_title("normalized motor commands", fontsize=10)

    for ax in (ax_resp, ax_u, ax_cmd):
        ax.grid(True, alpha=0.3)
    ax_cmd.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0)
    fig.suptitle(_title(log), fontsize=13)
    fig.supxlabel(_caption(log, ned=ref.axis == "altitude", vehicle=vehicle), fontsize=8,
                  color="0.3")
    return fig


def _steps_compare_figure(logs: Sequence[FlightLog], vehicle: int) -> Figure:
    ref = logs[0].scenario.reference
    fig = _new_figure(9.0, 8.0)
    ax_resp, ax_u, ax_cmd = fig.subplots(3, 1, sharex=True)
    longest = max(logs, key=lambda lg: lg.t_s.size)
    t, _, target = step_series(longest, vehicle)
    ax_resp.plot(t, target, drawstyle="steps-post", **_REF_STYLE)
    j_u, u_label = _DRIVING_INPUT[ref.axis]
    for i, log in enumerate(logs):
        color = f"C{i % 10}"
        t, flown, _ = step_series(log, vehicle)
        label = flight_label(log)
        ax_resp.plot(t, flown, color=color, linewidth=1.5, label=label)
        ax_u.plot(t, _finite(log.u[:, vehicle, j_u]), color=color, linewidth=1.2, label=label)
        cmd = _finite(log.command[:, vehicle, :])
        lo, hi = np.nanmin(cmd, axis=1), np.nanmax(cmd, axis=1)
        ax_cmd.fill_between(t, lo, hi, color=color, alpha=0.25, linewidth=0)
        ax_cmd.plot(t, hi, color=color, linewidth=0.8, label=label)
        ax_cmd.plot(t, lo, color=color, linewidth=0.8)
    ax_resp.set_ylabel(STEP_LABELS[ref.axis])
    ax_resp.set_title(f"{ref.axis} response", fontsize=10)
    ax_resp.legend(loc="best")
    ax_u.set_ylabel(u_label)
    ax_u.set_title(f"virtual input driving {ref.axis} (after saturation)", fontsize=10)
    ax_cmd.set_ylabel("motor command\nOmega/Omega_max [-]")
    ax_cmd.set_title("motor command range (min to max over the 4 motors)", fontsize=10)
    ax_cmd.set_xlabel("time [s]")
    for ax in (ax_resp, ax_u, ax_cmd):
        ax.grid(True, alpha=0.3)
    t_end = max(lg.t_s[-1] for lg in logs)
    ax_cmd.set_xlim(0.0, t_end if t_end > 0 else 1.0)
    fig.suptitle(f"{logs[0].scenario.name}: " + ", ".join(flight_label(lg) for lg in logs),
                 fontsize=13)
    fig.supxlabel(_caption(logs[0], ned=ref.axis == "altitude"), fontsize=8, color="0.3")
    return fig


# ---------------------------------------------------------------------------
# Trajectory scenarios (Figures 15-20)
# ---------------------------------------------------------------------------

_POS_LABELS = ("x (north) [m]", "y (east) [m]", "height = -z [m]")
_POS_NAMES = ("x", "y", "height")


def _trajectory_axes(fig: Figure):
    gs = fig.add_gridspec(4, 2, width_ratios=[1.15, 1.0])
    ax3 = fig.add_subplot(gs[:, 0], projection="3d")
    ax_x = fig.add_subplot(gs[0, 1])
    panels = [ax_x] + [fig.add_subplot(gs[k, 1], sharex=ax_x) for k in (1, 2, 3)]
    ax3.set_xlabel("x (north) [m]", labelpad=10)
    ax3.set_ylabel("y (east) [m]", labelpad=10)
    ax3.set_zlabel("height = -z [m]", labelpad=12)
    for ax, label in zip(panels[:3], _POS_LABELS):
        ax.set_ylabel(label)
    panels[3].set_xlabel("time [s]")
    for ax in panels:
        ax.grid(True, alpha=0.3)
    for ax in panels[:3]:
        ax.tick_params(labelbottom=False)
    return ax3, panels


def _finish_3d(ax3, ref: np.ndarray, *flowns: np.ndarray) -> bool:
    """Equal metric scale on the three axes, around the reference and the flown paths.

    A flight that wanders off (diverges) is clipped to the reference's bounding box grown by its
    span on each side (the time panels still show all of it); returns True when clipped.
    """
    r_lo, r_hi = np.nanmin(ref, axis=0), np.nanmax(ref, axis=0)
    margin = max(float(np.max(r_hi - r_lo)), 2.0)
    box_lo, box_hi = r_lo - margin, r_hi + margin
    pts = np.concatenate([ref] + [f[np.all(np.isfinite(f), axis=1)] for f in flowns])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    clipped = bool(np.any(lo < box_lo) or np.any(hi > box_hi)
                   or any(not np.all(np.isfinite(f)) for f in flowns))
    set_equal_3d(ax3, np.maximum(lo, box_lo), np.minimum(hi, box_hi))
    return clipped


def _title_3d(clipped: bool) -> str:
    return "3-D path" + ("\n(a flight leaves this view: see the time panels)" if clipped else "")


def _trajectory_figure(log: FlightLog, vehicle: int) -> Figure:
    flown, ref = _positions(log, vehicle)
    t = log.t_s
    fig = _new_figure(15.0, 9.5)
    ax3, panels = _trajectory_axes(fig)

    ax3.plot(ref[:, 0], ref[:, 1], ref[:, 2], axlim_clip=True, **_REF_STYLE)
    ax3.plot(flown[:, 0], flown[:, 1], flown[:, 2], color="C0", linewidth=1.5, label="flown",
             axlim_clip=True)
    ax3.scatter(*ref[0], color="black", marker="o", s=30, label="start")
    ax3.legend(loc="upper left")
    ax3.set_title(_title_3d(_finish_3d(ax3, ref, flown)), fontsize=11)

    error = ref - flown
    for k, ax in enumerate(panels[:3]):
        ax.plot(t, ref[:, k], **_REF_STYLE)
        ax.plot(t, flown[:, k], color="C0", linewidth=1.4, label="flown")
        m = tracking_metrics(ref[:, k], flown[:, k])
        ax.set_title(f"{_POS_NAMES[k]}: MSE {_fmt(m.mse, '.3g', ' m²')}, NRMSE "
                     f"{_fmt(m.nrmse_pct, '.2f', ' %')}, goodness "
                     f"{_fmt(m.goodness_pct, '.2f', ' %')}  (eqs. 59-61)", fontsize=9, loc="right")
    panels[0].legend(loc="best", fontsize=8)
    ax_e = panels[3]
    for k in range(3):
        ax_e.plot(t, error[:, k], color=f"C{k + 1}", linewidth=1.1, label=f"e_{_POS_NAMES[k]}")
    ax_e.plot(t, np.linalg.norm(error, axis=1), color="black", linewidth=1.2, label="|e|")
    ax_e.set_ylabel("error ref - flown [m]")
    ax_e.legend(loc="best", fontsize=8, ncol=4)
    ax_e.set_title("tracking error", fontsize=9, loc="right")
    ax_e.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0)

    fig.suptitle(_title(log), fontsize=13)
    fig.supxlabel(_caption(log, ned=True, vehicle=vehicle), fontsize=8, color="0.3")
    return fig


def _trajectories_compare_figure(logs: Sequence[FlightLog], vehicle: int) -> Figure:
    fig = _new_figure(15.0, 9.5)
    ax3, panels = _trajectory_axes(fig)
    longest = max(logs, key=lambda lg: lg.t_s.size)
    _, ref = _positions(longest, vehicle)
    t = longest.t_s
    ax3.plot(ref[:, 0], ref[:, 1], ref[:, 2], axlim_clip=True, **_REF_STYLE)
    ax3.scatter(*ref[0], color="black", marker="o", s=30, label="start")
    for k, ax in enumerate(panels[:3]):
        ax.plot(t, ref[:, k], **_REF_STYLE)
    flowns = []
    for i, log in enumerate(logs):
        color, label = f"C{i % 10}", flight_label(log)
        flown, ref_i = _positions(log, vehicle)
        flowns.append(flown)
        ax3.plot(flown[:, 0], flown[:, 1], flown[:, 2], color=color, linewidth=1.3, label=label,
                 axlim_clip=True)
        for k, ax in enumerate(panels[:3]):
            ax.plot(log.t_s, flown[:, k], color=color, linewidth=1.2, label=label)
        err = np.linalg.norm(ref_i - flown, axis=1)
        rms = float(np.sqrt(np.mean(err ** 2))) if np.all(np.isfinite(err)) else float("nan")
        panels[3].plot(log.t_s, err, color=color, linewidth=1.2,
                       label=f"{label} (RMS {_fmt(rms, '.3g', ' m')})")
    ax3.legend(loc="upper left")
    ax3.set_title(_title_3d(_finish_3d(ax3, ref, *flowns)), fontsize=11)
    panels[0].legend(loc="best", fontsize=8)
    panels[3].set_ylabel("|ref - flown| [m]")
    panels[3].set_title("tracking error norm", fontsize=9, loc="right")
    panels[3].legend(loc="best", fontsize=8)
    t_end = max(lg.t_s[-1] for lg in logs)
    panels[3].set_xlim(0.0, t_end if t_end > 0 else 1.0)
    fig.suptitle(f"{logs[0].scenario.name}: " + ", ".join(flight_label(lg) for lg in logs),
                 fontsize=13)
    fig.supxlabel(_caption(logs[0], ned=True), fontsize=8, color="0.3")
    return fig


# ---------------------------------------------------------------------------
# Public API
# ---------------------------------------------------------------------------


def flight_figure(log: FlightLog, vehicle: int = 0) -> Figure:
    """The figure of one flight (vehicle ``vehicle`` of the log), not saved.

    Step scenarios: 3 panels sharing the time axis, in ``fig.axes`` order
    [response, U1, motor commands, U2-U4 (right twin of the U1 panel)].
    Trajectory scenarios: [3-D path, x, y, height, tracking error].
    """
    if isinstance(log.scenario.reference, StepsReference):
        return _step_figure(log, vehicle)
    return _trajectory_figure(log, vehicle)


def flights_figure(logs: Sequence[FlightLog], vehicle: int = 0) -> Figure:
    """Several flights of the same scenario reference overlaid (e.g. PD, SMC and BSC).

    Step scenarios: [response, driving virtual input, motor command range]; trajectory
    scenarios: [3-D path, x, y, height, tracking error norm]. Legend "CONTROLLER gains_name".
    """
    logs = list(logs)
    if not logs:
        raise ValueError("no flights to plot")
    first = logs[0].scenario.reference
    for log in logs[1:]:
        if log.scenario.reference != first:
            raise ValueError(f"flights of different references cannot be overlaid: "
                             f"{logs[0].scenario.name!r} and {log.scenario.name!r}")
    if isinstance(first, StepsReference):
        return _steps_compare_figure(logs, vehicle)
    return _trajectories_compare_figure(logs, vehicle)


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Save ``fig`` (format from the suffix; ``.png`` appended when there is none)."""
    path = Path(path)
    if not path.suffix:
        path = path.with_suffix(".png")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=_DPI)
    return path


def plot_flight(log: FlightLog, path: str | Path, vehicle: int = 0) -> Path:
    """Draw one flight (see :func:`flight_figure`) and save it to ``path``; returns the path."""
    return save_figure(flight_figure(log, vehicle), path)


def plot_flights(logs: Sequence[FlightLog], path: str | Path, vehicle: int = 0) -> Path:
    """Overlay flights of one scenario (see :func:`flights_figure`), save to ``path``."""
    return save_figure(flights_figure(logs, vehicle), path)
