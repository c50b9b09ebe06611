"""The flight core: gains, the controller registry and the compiled laws, without I/O or clocks.

Every law is a pure kernel on packed arrays (layouts in ``layout``) with a leading batch axis
in ``controllers.control_batch``; ``flight_controller.FlightController`` holds one vehicle's
(or a population's) packed gains and model. May import ``autopilot.model`` and ``link``.
"""
