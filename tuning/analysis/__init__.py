"""What a flight scored: metrics, the one J of eq. (56), scores, plots, reports, latency sweeps.

* ``metrics``: step, integral and tracking metrics of signals (eq. 59-61);
* ``objective``: J of eq. (56) with its weights, for reports and for the tuner alike;
* ``scoring``: the metrics and J of a ``FlightLog``;
* ``plots``, ``log_plots``, ``axes3d``, ``export``: figures of flights and tlogs, CSV export;
* ``paper_tables``, ``paper_report``, ``tuning_report``: the paper's tables and ours beside them;
* ``latency_sweep``: metrics against link delay; ``robustness``: metrics against a model
  mismatch (the autopilot's mass and inertia scaled against the plant's).

May import ``tuning.flights`` and what is below it; never ``tuning.search`` or the CLI.
"""
