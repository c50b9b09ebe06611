"""Warm templates: processes that have imported and compiled everything a pair needs.

Starting a fresh interpreter for a plant or an autopilot costs most of a second here (imports
and loading the numba cache). A tuning worker instead calls ``warm_template`` once; every pair
it then forks (``tuning.flights.pairs.fly_over_link(..., fork=True)``) starts with the compiled
kernels already in memory, in milliseconds. ``tuning.search.dask_plugin.WarmTemplatePlugin``
does the same for each worker of a Dask cluster.
"""

from __future__ import annotations

import gc

import numpy as np

from autopilot.control.flight_controller import FlightController
from autopilot.failures import new_failure_state
from autopilot.control.gains import CONTROLLERS, default_preset, load_gains
from autopilot.model import load_model
from autopilot.references import StepsReference
from autopilot.sensing import warm_sensing
from autopilot.sitl import AutopilotProcess, ReferenceCommander
from autopilot.tick import warm_control_tick
from link.jit import compile_lock
from link.mavlink import UdpEndpoint
from plant.airframe import Airframe, load_airframe
from plant.sitl import PlantConfig, PlantProcess


def _warm_plants_and_controllers(airframe: Airframe, endpoint: UdpEndpoint) -> None:
    """The codec, both plants' kernels and the three controllers' (about half the compiling)."""
    endpoint.hot.warm_up()
    for actuator in ("esc", "ideal"):
        PlantProcess(PlantConfig(airframe=airframe, actuator=actuator), endpoint).warm_up()
    for controller in CONTROLLERS:
        gains = load_gains(default_preset(controller))
        odometry = np.zeros((1, 13))
        odometry[0, 6] = 1.0
        flight_controller = FlightController(gains, load_model(), 1000.0)
        flight_controller.update(0, odometry, np.zeros(18), True)
    # the autopilot process's control tick (one compiled call over the controllers' kernels)
    warm_control_tick(flight_controller, np.zeros((0, 4), dtype=np.int64), new_failure_state())


def warm_template(airframe: Airframe | None = None, first: int = 0) -> None:
    """Import the process entry points and compile every kernel a plant or autopilot runs.

    Each process's own ``warm_up`` is called on a scratch instance (both actuators, the three
    controllers), so forked children find the machine code in memory. The compiling comes in
    two parts of about equal cost, the filter and the rest, each under its lock
    (``link.jit.compile_lock``) and started at part ``first``: two processes warming at once
    from a cold cache (two test workers, ``first`` 0 and 1) compile one part each and load the
    other's, in about half the time one takes alone.
    """
    import autopilot.__main__  # noqa: F401  (the forked children run these mains)
    import plant.__main__  # noqa: F401

    airframe = airframe or load_airframe()
    model = load_model()
    endpoint = UdpEndpoint(("127.0.0.1", 0))
    try:
        parts = (("estimator", warm_sensing),
                 ("plants-controllers", lambda: _warm_plants_and_controllers(airframe, endpoint)))
        for k in range(len(parts)):
            name, warm = parts[(first + k) % len(parts)]
            with compile_lock(name):
                warm()
        reference = StepsReference(axis="roll", times_s=(0.0,), values=(5.0,))
        for controller in CONTROLLERS:  # every kernel is compiled by now: these load them
            gains = load_gains(default_preset(controller))
            commander = ReferenceCommander(reference, 1.0 / gains.options.inner_rate_hz)
            AutopilotProcess(gains, model, endpoint, commander).warm_up()
            commander.setpoint(0.0, np.zeros(13))
    finally:
        endpoint.close()
    # keep the template's objects out of the collector's reach: a collection in a forked child
    # would otherwise touch (and copy) every page holding them
    gc.freeze()
