"""Tests for tuning.analysis.plots: files written, figure structure, data against the scenario.

Expected data come from the scenario reference functions and from the scalar
``link.frames.quat_to_euler``, never from the plotting module itself.
"""

from __future__ import annotations

import dataclasses

import matplotlib
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from autopilot.control.gains import load_gains
from autopilot.control.layout import R_EUL, R_POS
from link.frames import quat_to_euler
from plant.airframe import load_airframe
from tuning.analysis.plots import (
    flight_figure,
    flight_label,
    flights_figure,
    plot_flight,
    plot_flights,
)
from tuning.flights.inprocess import simulate
from tuning.flights.setup import FlightSetup
from tuning.scenarios import load_scenario

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
STEP_YLABELS = {"roll [deg]", "U1 thrust [N]", "U2, U3, U4 torques [N m]",
                "motor command\nOmega/Omega_max [-]"}


@pytest.fixture(scope="module")
def airframe():
    return load_airframe()


def fly(name: str, duration_s: float, preset: str, airframe):
    scenario = dataclasses.replace(load_scenario(name), duration_s=duration_s)
    return simulate(FlightSetup.of(scenario, load_gains(preset), airframe, gains_name=preset))


@pytest.fixture(scope="module")
def roll_logs(airframe):
    return [fly("step-roll", 0.5, p, airframe) for p in ("pd-ga", "smc-ga")]


@pytest.fixture(scope="module")
def helix_logs(airframe):
    return [fly("helix", 2.0, p, airframe) for p in ("pd-ga", "smc-ga")]


def assert_png(path, returned) -> None:
    assert returned == path
    assert path.is_file()
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > 10_000


def line_by_label(ax, label: str):
    lines = [ln for ln in ax.get_lines() if ln.get_label() == label]
    assert len(lines) == 1, [ln.get_label() for ln in ax.get_lines()]
    return lines[0]


def axis_with_ylabel(fig, label: str):
    (ax,) = [ax for ax in fig.axes if ax.get_ylabel() == label]
    return ax


# ---------------------------------------------------------------------------
# Step scenarios
# ---------------------------------------------------------------------------


def test_step_flight_png(roll_logs, tmp_path):
    path = tmp_path / "step-roll.png"
    assert_png(path, plot_flight(roll_logs[0], path))


def test_step_figure_axes_labels_and_title(roll_logs):
    fig = flight_figure(roll_logs[0])
    assert isinstance(fig.canvas, FigureCanvasAgg)
    assert len(fig.axes) == 4  # response, U1, motors, and the U2-U4 twin of the U1 panel
    assert {ax.get_ylabel() for ax in fig.axes} == STEP_YLABELS
    assert fig.axes[2].get_xlabel() == "time [s]"
    title = fig.get_suptitle()
    assert "step-roll" in title and "PD" in title and "pd-ga" in title
    inputs = axis_with_ylabel(fig, "U2, U3, U4 torques [N m]")
    assert len(inputs.get_lines()) == 3
    motors = axis_with_ylabel(fig, "motor command\nOmega/Omega_max [-]")
    assert [ln.get_label() for ln in motors.get_lines()] == [f"motor {i}" for i in (1, 2, 3, 4)]


def test_step_reference_and_response_in_degrees(roll_logs):
    log = roll_logs[0]
    ax = axis_with_ylabel(flight_figure(log), "roll [deg]")
    ref = line_by_label(ax, "reference")
    expected = np.degrees(log.scenario.reference(log.t_s)[:, R_EUL])
    np.testing.assert_allclose(ref.get_xdata(), log.t_s)
    np.testing.assert_allclose(ref.get_ydata(), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref.get_ydata(), 5.0)  # the scenario's 5 deg step from t = 0
    flown = line_by_label(ax, "flown")
    roll = [quat_to_euler(np.ascontiguousarray(q))[0] for q in log.odometry[:, 0, 6:10]]
    np.testing.assert_allclose(flown.get_ydata(), np.degrees(roll), rtol=0, atol=1e-9)
    u = axis_with_ylabel(flight_figure(log), "U1 thrust [N]")
    np.testing.assert_allclose(u.get_lines()[0].get_ydata(), log.u[:, 0, 0])


def test_altitude_step_shows_height(airframe):
    log = fly("step-altitude", 0.5, "pd-ga", airframe)
    fig = flight_figure(log)
    ax = axis_with_ylabel(fig, "height [m]")
    np.testing.assert_allclose(line_by_label(ax, "reference").get_ydata(), 2.0)
    np.testing.assert_allclose(line_by_label(ax, "flown").get_ydata(), -log.odometry[:, 0, 2])
    assert "NED" in fig.get_supxlabel() and "height = -z" in fig.get_supxlabel()


def test_plot_flights_steps(roll_logs, tmp_path):
    fig = flights_figure(roll_logs)
    ax = axis_with_ylabel(fig, "roll [deg]")
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert labels == ["reference", "PD pd-ga", "SMC smc-ga"]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == labels
    assert {a.get_ylabel() for a in fig.axes} == {
        "roll [deg]", "U2 = tau_phi [N m]", "motor command\nOmega/Omega_max [-]"}
    path = tmp_path / "cmp" / "step-roll"  # parent directory created, no suffix: PNG
    assert_png(path.with_suffix(".png"), plot_flights(roll_logs, path))


# ---------------------------------------------------------------------------
# Trajectory scenarios
# ---------------------------------------------------------------------------


def test_trajectory_figure(helix_logs, tmp_path):
    log = helix_logs[0]
    fig = flight_figure(log)
    assert len(fig.axes) == 5
    ax3 = fig.axes[0]
    assert ax3.name == "3d"
    assert (ax3.get_xlabel(), ax3.get_ylabel(), ax3.get_zlabel()) == (
        "x (north) [m]", "y (east) [m]", "height = -z [m]")
    assert [a.get_ylabel() for a in fig.axes[1:]] == [
        "x (north) [m]", "y (east) [m]", "height = -z [m]", "error ref - flown [m]"]
    assert fig.axes[4].get_xlabel() == "time [s]"
    assert "NED" in fig.get_supxlabel()
    assert [t.get_text() for t in ax3.get_legend().get_texts()] == ["reference", "flown", "start"]
    ref = log.scenario.reference(log.t_s)[:, R_POS:R_POS + 3]
    for k, sign in ((0, 1.0), (1, 1.0), (2, -1.0)):
        ax = fig.axes[1 + k]
        np.testing.assert_allclose(line_by_label(ax, "reference").get_ydata(), sign * ref[:, k])
        np.testing.assert_allclose(line_by_label(ax, "flown").get_ydata(),
                                   sign * log.odometry[:, 0, k])
        assert "MSE" in ax.get_title(loc="right")
    path = tmp_path / "helix.png"
    assert_png(path, plot_flight(log, path))


def test_flights_figure_trajectory(helix_logs):
    fig = flights_figure(helix_logs)
    assert len(fig.axes) == 5
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert texts == ["reference", "start", "PD pd-ga", "SMC smc-ga"]
    assert [flight_label(lg) for lg in helix_logs] == ["PD pd-ga", "SMC smc-ga"]
    err = fig.axes[4]
    assert err.get_ylabel() == "|ref - flown| [m]"
    assert [ln.get_label().split(" (RMS")[0] for ln in err.get_lines()] == ["PD pd-ga", "SMC smc-ga"]


def test_diverged_flight_still_plots(helix_logs):
    log = helix_logs[0]
    odometry = log.odometry.copy()
    odometry[:, 0, 2] += np.linspace(0.0, 1e4, odometry.shape[0])  # falls 10 km
    odometry[-5:, 0, :3] = np.nan
    bad = dataclasses.replace(log, odometry=odometry)
    fig = flight_figure(bad)
    assert "leaves this view" in fig.axes[0].get_title()
    assert "n/a" in fig.axes[1].get_title(loc="right")
    fig.draw_without_rendering()  # NaN and far-off samples do not break drawing


# ---------------------------------------------------------------------------
# Errors and global state
# ---------------------------------------------------------------------------


def test_plot_flights_rejects_mixed_or_empty(roll_logs, helix_logs, tmp_path):
    with pytest.raises(ValueError, match="no flights"):
        plot_flights([], tmp_path / "x.png")
    with pytest.raises(ValueError, match="different references"):
        flights_figure([roll_logs[0], helix_logs[0]])
    with pytest.raises(IndexError):
        flight_figure(roll_logs[0], vehicle=1)


def test_other_formats_and_no_global_state(roll_logs, tmp_path):
    backend = matplotlib.get_backend()
    import matplotlib.pyplot as plt  # already-imported pyplot must not matter

    before = plt.get_fignums()
    path = plot_flight(roll_logs[0], tmp_path / "step.pdf")
    assert path.read_bytes()[:4] == b"%PDF"
    assert plt.get_fignums() == before
    assert matplotlib.get_backend() == backend
