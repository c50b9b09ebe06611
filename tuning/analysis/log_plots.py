"""Figures of a flight read back from a telemetry log (``.tlog``): path, height and attitude.

``quadsitl plot flight.tlog`` draws :func:`tlog_figure`:

* the flown path in 3-D (x north, y east, height) and seen from above (east right, north up,
  equal scale), from ``LOCAL_POSITION_NED``; a log without it falls back to
  ``GLOBAL_POSITION_INT``, converted to local NED around the first fix with :mod:`link.geo`;
* height = -z over time, and roll, pitch and yaw (degrees, yaw unwrapped) from ``ATTITUDE``.

Time is the vehicle's own clock: the messages' ``time_boot_ms``, in seconds from the drawn
system's first position or attitude message. The tlog's record stamps are the receiver's wall
clock, so a flight flown at ``quadsitl sitl --speed 3`` would plot three times too short against
them; they give only the wall span in the title. When several systems are in the log, the first
one that sent a position is drawn. As in :mod:`tuning.analysis.plots`, each
figure is a :class:`matplotlib.figure.Figure` on its own Agg canvas (no pyplot).
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from link.geo import Home, geodetic_to_ned
from link.tlog import read_tlog
from tuning.analysis.axes3d import set_equal_3d

__all__ = ["NoPositionError", "TlogSeries", "plot_tlog", "tlog_figure", "tlog_series"]

_DPI = 120
_NED_NOTE = "NED frame (x north, y east, z down): height = -z."


class NoPositionError(ValueError):
    """The log holds no position message (LOCAL_POSITION_NED or GLOBAL_POSITION_INT)."""


@dataclass
class TlogSeries:
    """Time series extracted from a tlog, times in s of the vehicle's clock from its first
    drawn message (``time_boot_ms``), NED metres, radians; ``wall_s`` the log's record span."""

    path: Path
    duration_s: float
    position_source: str  # "LOCAL_POSITION_NED" or "GLOBAL_POSITION_INT"
    system_id: int
    t_pos_s: np.ndarray  # (n,)
    ned_m: np.ndarray  # (n, 3) x north, y east, z down
    t_att_s: np.ndarray  # (m,)
    rpy_rad: np.ndarray  # (m, 3) roll, pitch, yaw (yaw unwrapped)
    counts: Counter = field(default_factory=Counter)
    home: Home | None = None  # the first fix, when positions came from GLOBAL_POSITION_INT
    wall_s: float = 0.0

    @property
    def systems(self) -> set[int]:
        """System ids seen in the log."""
        return {int(k.split(":")[0]) for k in self.counts}


def tlog_series(path: str | os.PathLike) -> TlogSeries:
    """Positions and attitudes of one vehicle in the tlog ``path``; raises NoPositionError."""
    path = Path(path)
    records = read_tlog(path)
    if not records:
        raise NoPositionError(f"{path} holds no MAVLink messages")
    t0 = records[0][0]
    counts: Counter = Counter()
    for _, msg in records:
        counts[f"{msg.get_srcSystem()}:{msg.get_type()}"] += 1

    def first_system(kind: str) -> int | None:
        return next((m.get_srcSystem() for _, m in records if m.get_type() == kind), None)

    source, system = "LOCAL_POSITION_NED", first_system("LOCAL_POSITION_NED")
    home = None
    if system is not None:
        rows = [(m.time_boot_ms, m.x, m.y, m.z) for _, m in records
                if m.get_type() == source and m.get_srcSystem() == system]
    else:
        source = "GLOBAL_POSITION_INT"
        fixes = [(t, m) for t, m in records if m.get_type() == source and (m.lat or m.lon)]
        if not fixes:
            raise NoPositionError(
                f"{path} has no position messages (no LOCAL_POSITION_NED, no GLOBAL_POSITION_INT "
                f"with a fix): nothing to draw; message types: "
                f"{', '.join(sorted({m.get_type() for _, m in records}))}")
        system = fixes[0][1].get_srcSystem()
        first = fixes[0][1]
        home = Home(first.lat * 1e-7, first.lon * 1e-7, first.alt * 1e-3)
        rows = [(m.time_boot_ms, *geodetic_to_ned(m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3, home))
                for _, m in fixes if m.get_srcSystem() == system]
    pos = np.array(rows, dtype=float).reshape(-1, 4)
    att = np.array([(m.time_boot_ms, m.roll, m.pitch, m.yaw) for _, m in records
                    if m.get_type() == "ATTITUDE" and m.get_srcSystem() == system],
                   dtype=float).reshape(-1, 4)
    if len(att):
        att[:, 3] = np.unwrap(att[:, 3])
    stamps_ms = np.concatenate([pos[:, 0], att[:, 0]])
    first_ms = stamps_ms.min()
    return TlogSeries(
        path=path, duration_s=(stamps_ms.max() - first_ms) * 1e-3, position_source=source,
        system_id=system, t_pos_s=(pos[:, 0] - first_ms) * 1e-3, ned_m=pos[:, 1:],
        t_att_s=(att[:, 0] - first_ms) * 1e-3, rpy_rad=att[:, 1:], counts=counts, home=home,
        wall_s=(records[-1][0] - t0) * 1e-6)


def _equal_3d(ax3, pts: np.ndarray) -> None:
    set_equal_3d(ax3, np.nanmin(pts, axis=0), np.nanmax(pts, axis=0))


def tlog_figure(path: str | os.PathLike) -> Figure:
    """The figure of the tlog ``path`` (see the module docstring); raises NoPositionError."""
    s = tlog_series(path)
    fig = Figure(figsize=(14.0, 9.0), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(4, 2, width_ratios=[1.1, 1.0])
    ax3 = fig.add_subplot(gs[0:2, 0], projection="3d")
    top = fig.add_subplot(gs[2:4, 0])
    ax_h = fig.add_subplot(gs[0, 1])
    ax_att = [ax_h] + [fig.add_subplot(gs[k, 1], sharex=ax_h) for k in (1, 2, 3)]

    x, y, h = s.ned_m[:, 0], s.ned_m[:, 1], -s.ned_m[:, 2]
    ax3.plot(x, y, h, color="C0", linewidth=1.5, label="flown")
    ax3.scatter([x[0]], [y[0]], [h[0]], color="green", marker="o", s=30, label="start")
    ax3.scatter([x[-1]], [y[-1]], [h[-1]], color="red", marker="x", s=40, label="end")
    ax3.set_xlabel("x (north) [m]", labelpad=10)
    ax3.set_ylabel("y (east) [m]", labelpad=10)
    ax3.set_zlabel("height = -z [m]", labelpad=12)
    ax3.set_title(f"3-D path ({s.position_source})", fontsize=11)
    ax3.legend(loc="upper left", fontsize=8)
    _equal_3d(ax3, np.column_stack([x, y, h]))

    top.plot(y, x, color="C0", linewidth=1.4)
    top.scatter([y[0]], [x[0]], color="green", marker="o", s=30, label="start", zorder=3)
    top.scatter([y[-1]], [x[-1]], color="red", marker="x", s=40, label="end", zorder=3)
    top.set_xlabel("y (east) [m]")
    top.set_ylabel("x (north) [m]")
    top.set_aspect("equal", adjustable="datalim")
    top.set_title("top view", fontsize=11)
    top.grid(True, alpha=0.3)
    top.legend(loc="best", fontsize=8)

    ax_h.plot(s.t_pos_s, h, color="C0", linewidth=1.4)
    ax_h.set_ylabel("height = -z [m]")
    labels = ("roll [deg]", "pitch [deg]", "yaw [deg]")
    for k, ax in enumerate(ax_att[1:]):
        ax.set_ylabel(labels[k])
        if len(s.t_att_s):
            ax.plot(s.t_att_s, np.degrees(s.rpy_rad[:, k]), color=f"C{k + 1}", linewidth=1.2)
        else:
            ax.text(0.5, 0.5, "no ATTITUDE messages in the log", transform=ax.transAxes,
                    ha="center", va="center", color="0.4")
    for ax in ax_att:
        ax.grid(True, alpha=0.3)
    for ax in ax_att[:3]:
        ax.tick_params(labelbottom=False)
    ax_att[3].set_xlabel("vehicle time (time_boot_ms) since its first message [s]")
    ax_att[0].set_xlim(0.0, s.duration_s if s.duration_s > 0 else 1.0)

    others = s.systems - {s.system_id}
    note = f"; other systems in the log: {sorted(others)}" if others else ""
    fig.suptitle(f"{s.path.name}: {s.duration_s:.1f} s of vehicle time ({s.wall_s:.1f} s of "
                 f"wall-clock record), system {s.system_id}", fontsize=13)
    n_att = len(s.t_att_s)
    fig.supxlabel(f"{len(s.t_pos_s)} {s.position_source} and {n_att} ATTITUDE messages"
                  + (f", local frame around the first fix {s.home.lat_deg:.7f}, "
                     f"{s.home.lon_deg:.7f}, {s.home.alt_m:.1f} m" if s.home else "")
                  + f"{note}. {_NED_NOTE}", fontsize=8, color="0.3")
    return fig


def plot_tlog(path: str | os.PathLike, out: str | os.PathLike | None = None) -> Path:
    """Draw the tlog ``path`` and save it to ``out`` (default: the log's name with ``.png``).

    The format follows the suffix of ``out`` (PNG when there is none). Returns the written path.
    """
    out = Path(path).with_suffix(".png") if out is None else Path(out)
    if not out.suffix:
        out = out.with_suffix(".png")
    fig = tlog_figure(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=_DPI)
    return out
