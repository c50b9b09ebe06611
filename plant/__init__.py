"""The plant process: the ST-450's airframe, rigid-body dynamics, BLDC motors and ESCs, wind,
sensors and the fixed-step integrator behind a MAVLink socket. Imports only ``link``.
"""
