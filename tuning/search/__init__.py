"""The tuner: optimizers, the tuning problem of one loop, evaluators, executors, tuning runs.

* ``optimizer``: the ask/tell protocol every optimizer follows; ``ga`` (MATLAB ``ga``) and
  ``pso`` (MATLAB ``particleswarm``, the paper's MPSO) implement it;
* ``problem``: which gains a loop search varies, what it flies, its J;
* ``evaluators``: J of a population, in one batch flight or one SITL pair per candidate;
* ``executors``: where evaluations run (local worker processes, a Dask cluster);
* ``tuner``: a checkpointed study of trials, its run directory and summary.

May import ``tuning.analysis``, ``tuning.flights`` and what is below them; never the CLI.
"""
