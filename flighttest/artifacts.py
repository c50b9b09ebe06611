"""What a flight test leaves behind: the tlog, truth and estimate as CSV, a plot, the processes'
output and the command line that flies it again."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np

from flighttest.vehicle import SitlVehicle

CSV_COLUMNS = ("t_s", "true_north_m", "true_east_m", "true_down_m", "true_vn_m_s", "true_ve_m_s",
               "true_vd_m_s", "true_qw", "true_qx", "true_qy", "true_qz", "true_tilt_deg",
               "est_north_m", "est_east_m", "est_down_m", "est_vn_m_s", "est_ve_m_s",
               "est_vd_m_s", "est_roll_rad", "est_pitch_rad", "est_yaw_rad", "height_m", "mode",
               "armed", "landed")


def write_csv(vehicle: SitlVehicle, path: Path) -> None:
    """One row per step of the test (``STEP_S`` of simulated time): truth and estimate."""
    with open(path, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(CSV_COLUMNS)
        for s in vehicle.records:
            t = s.truth
            est = ([""] * 9 if s.estimate is None else
                   [*s.estimate.position_ned, *s.estimate.velocity_ned, *s.estimate.euler])
            out.writerow([f"{s.t_s:.3f}", *(repr(float(v)) for v in t.position_ned),
                          *(repr(float(v)) for v in t.velocity_ned),
                          *(repr(float(v)) for v in t.quaternion), f"{t.tilt_deg:.3f}",
                          *(v if v == "" else repr(float(v)) for v in est),
                          f"{s.height_m:.4f}", s.mode, int(s.armed), s.landed])


def write_plot(vehicle: SitlVehicle, path: Path, title: str) -> None:
    """The track seen from above and the height above home against simulated time, truth and
    estimate."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    records = vehicle.records
    t = np.array([s.t_s for s in records])
    truth = np.array([s.truth.position_ned for s in records])
    home_d = np.array([0.0 if s.home_ned is None else s.home_ned[2] for s in records])
    est = np.array([s.estimate.position_ned if s.estimate is not None else [np.nan] * 3
                    for s in records])
    fig, (top, side) = plt.subplots(1, 2, figsize=(11, 4.5))
    top.plot(truth[:, 1], truth[:, 0], label="truth")
    top.plot(est[:, 1], est[:, 0], "--", label="estimate")
    top.set(xlabel="east [m]", ylabel="north [m]", title="track (local NED)")
    top.axis("equal")
    top.legend()
    side.plot(t, home_d - truth[:, 2], label="truth")
    side.plot(t, home_d - est[:, 2], "--", label="estimate")
    side.set(xlabel="simulated time [s]", ylabel="height above home [m]", title="height")
    side.legend()
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def keep(vehicle: SitlVehicle, directory: Path, title: str, repro: str) -> list[Path]:
    """Write every artifact of ``vehicle`` (closed, so its tlog is whole) to ``directory``;
    the files written."""
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name in ("flight.tlog", "plant.log", "autopilot.log"):
        source = vehicle.workdir / name
        if source.exists():
            written.append(Path(shutil.copy2(source, directory / name)))
    csv_path, png_path = directory / "truth-estimate.csv", directory / "track.png"
    if vehicle.records:
        write_csv(vehicle, csv_path)
        write_plot(vehicle, png_path, title)
        written += [csv_path, png_path]
    lines = directory / "last-lines.txt"
    lines.write_text(vehicle.processes.last_lines() + "\n")
    (directory / "repro.txt").write_text(repro + "\n")
    return written + [lines, directory / "repro.txt"]
