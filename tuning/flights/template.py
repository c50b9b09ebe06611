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

from autopilot.control.gains import CONTROLLERS, default_preset, load_gains
from autopilot.model import load_model
from autopilot.references import StepsReference
from autopilot.sitl import AutopilotProcess, ReferenceCommander
from link.mavlink import UdpEndpoint
from plant.airframe import Airframe, load_airframe
from plant.sitl import PlantConfig, PlantProcess


def warm_template(airframe: Airframe | None = None) -> None:
    """Import the process entry points and compile every kernel a plant or autopilot runs.

    Each process's own ``warm_up`` is called on a scratch instance (both actuators, the three
    controllers), so forked children find the machine code in memory.
    """
    import autopilot.__main__  # noqa: F401  (the forked children run these mains)
    import plant.__main__  # noqa: F401

    airframe = airframe or load_airframe()
    model = load_model()
    endpoint = UdpEndpoint(("127.0.0.1", 0))
    try:
        for actuator in ("esc", "ideal"):
            PlantProcess(PlantConfig(airframe=airframe, actuator=actuator), endpoint).warm_up()
        reference = StepsReference(axis="roll", times_s=(0.0,), values=(5.0,))
        for controller in CONTROLLERS:
            gains = load_gains(default_preset(controller))
            commander = ReferenceCommander(reference, 1.0 / gains.options.inner_rate_hz)
            AutopilotProcess(gains, model, endpoint, commander).warm_up()
            commander.setpoint(0.0, np.zeros(13))
    finally:
        endpoint.close()
    # keep the template's objects out of the collector's reach: a collection in a forked child
    # would otherwise touch (and copy) every page holding them
    gc.freeze()
