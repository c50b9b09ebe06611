"""Scenarios, metrics, the in-process flight, reports and the ``quadsitl`` command."""
