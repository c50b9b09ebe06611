"""The vehicle's power: the LiPo pack as data (``pack``), its equivalent circuit and discharge
(``battery``, pure functions) and the pack on board a plant (``supply``).

Imports only ``plant.airframe`` and ``link.config``: no process, socket or other concern of
the plant (``plant.battery_link`` puts it on the plant link).
"""
