"""What the vehicle should fly: arming, navigation, land detection and failsafes (PX4's seams).

Pure logic on the plant's clock and the odometry: no sockets. The ground-station face
(``autopilot.gcs``) talks to it through the methods of ``commander.VehicleCommander``.

* ``commander``: ``VehicleCommander``, the facade composing the units below;
* ``arming``: pre-arm checks, the arming state machine, home;
* ``navigator``: the flight modes (takeoff, land, RTL, offboard, hold), moving the commanded
  point of ``setpoint_shaper``; ``mission_flight``: AUTO.MISSION, the mission's legs in order;
* ``land_detector``: touchdown and liftoff;
* ``failsafes``: offboard, ground-station and sensor loss: what to do;
* ``mission``: mission items, their legs and the store the navigator flies;
* ``modes``, ``events``, ``settings``: PX4 modes and auto phases; the frozen messages to the
  ground-station face (verdicts, STATUSTEXTs, mission events, the status snapshot); the
  parameter protocol the units read their settings through.

It may import ``autopilot.control`` (the reference layout) and ``link``; never ``autopilot.gcs``.
"""
