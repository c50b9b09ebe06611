"""Options several ``quadsitl`` commands share: the plant's airframe and the autopilot's model."""

from __future__ import annotations

import argparse

from autopilot.model import DEFAULT_MODEL
from plant.airframe import DEFAULT_AIRFRAME


def add_vehicle_options(parser: argparse.ArgumentParser, model: bool = True) -> None:
    """``--airframe`` (the truth the plant flies) and, with ``model``, ``--model`` (what the
    autopilot believes; another file than the default flies with a model mismatch)."""
    parser.add_argument("--airframe", default=str(DEFAULT_AIRFRAME),
                        help="airframe YAML file of the vehicle the plant simulates")
    if model:
        parser.add_argument("--model", default=str(DEFAULT_MODEL), metavar="FILE",
                            help="vehicle model the autopilot designs against (default: st450, "
                                 "equal to the airframe)")
