"""Flight building: a scenario, gains, airframe and vehicle model turned into a flown ``FlightLog``.

* ``log``: ``FlightLog``, what every kind of flight records, the one input of the analysis;
* ``inprocess``: the compiled single-process loop (a batch of vehicles in one call), with the
  link impairments a pair would see (``link_schedule``: when samples and answers arrive);
* ``pairs``: a plant process and an autopilot process over UDP, spawned as fresh interpreters
  or forked from a warm template, their logs joined into a ``FlightLog``;
* ``template``: the warm template that forked pairs start from.

May import ``tuning.scenarios``, ``autopilot``, ``plant`` and ``link``; never the analysis,
search or CLI above it.
"""
