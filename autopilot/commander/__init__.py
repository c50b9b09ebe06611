"""What the vehicle should fly: arming, navigation, land detection and failsafes (PX4's seams).

Pure logic on the plant's clock and the odometry: no sockets. The ground-station face
(``autopilot.gcs``) talks to it through the methods of ``commander.VehicleCommander``.
"""
