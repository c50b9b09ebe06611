"""SITL flight tests with pytest: vehicles on free ports, waits in simulated time, artifacts.

``flighttest.plugin`` is the pytest plugin (installed with the package, through the
``pytest11`` entry point); ``flighttest.vehicle`` the API a test flies with; ``flighttest.launch``
starts a vehicle's two processes; ``flighttest.clock`` holds its simulated clock;
``flighttest.gcs`` is the test's ground station; ``flighttest.artifacts`` what a failed test
leaves. It speaks to the vehicle only as any client does (MAVLink over UDP, the plant's clock
pipe), so it imports ``link`` and nothing of the plant or the autopilot.
"""
