"""Everything above the two processes: scenarios, flights, analysis, the tuner and the CLI.

One subpackage per concern; imports run one way, each layer using only those below it::

    tuning.cli          the quadsitl command, one module per subcommand
    tuning.search       GA, MPSO, the tuning problem, evaluators, executors, tuning runs
    tuning.analysis     metrics, the one J of eq. (56), scores, plots, reports, latency sweeps
    tuning.flights      the one flight builder: in-process, spawned and forked pairs, FlightLog
    tuning.scenarios    scenario files and their loader
    autopilot, plant    the two processes (never import tuning)
    link                what both processes share

``tests/test_architecture.py`` reads every import with ``ast`` and enforces these rules.
"""
