"""The vehicle's face to ground stations: UDP links, telemetry streams, commands, parameters and
the mission protocol. It turns MAVLink into calls on the commander and the parameters.
"""
