"""Shared lower layer: typed configuration files now, MAVLink transport and process launching later.

Both the plant and the autopilot depend on this package; it depends on neither.
"""
