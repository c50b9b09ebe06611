"""The autopilot process: the nested loops at a fixed rate, and the vehicle ground stations fly.

* ``model``: the vehicle model the controllers design against (``models/*.yaml``), the
  autopilot's own belief about the vehicle, never read from the plant;
* ``control``: the flight core, pure compiled kernels: gains, the controller registry, inner
  PD/SMC/BSC laws, outer position loop, saturation and mixer;
* ``references``: the reference trajectories of scored flights (steps, helix, triangle, point);
* ``commander``: arming, navigator (flight modes and missions), land detector, failsafes;
* ``gcs``: the ground-station face: links, telemetry, commands, parameters, mission protocol;
* ``sitl``: the process loop (one HIL_ACTUATOR_CONTROLS per sensor tick); ``__main__`` its CLI.

Imports only ``link`` from outside itself: the autopilot and the plant meet only through MAVLink.
"""
