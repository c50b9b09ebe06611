"""What both processes share: MAVLink endpoints and the hot-path codec, the HIL message mapping,
link impairments, .tlog files and the logger, process launching, typed YAML loading with clear
errors, frame conversions and the compile decorator.

Both the plant and the autopilot depend on this package; it depends on neither, nor on tuning.
"""
