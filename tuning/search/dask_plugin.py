"""The Dask worker plugin that makes every worker of a cluster a warm template."""

from __future__ import annotations

from distributed import WorkerPlugin


class WarmTemplatePlugin(WorkerPlugin):
    """Warm each worker once (imports and compiled kernels) as it joins the cluster."""

    name = "quadsitl-warm-template"

    def setup(self, worker) -> None:
        from tuning.flights.template import warm_template
        warm_template()
