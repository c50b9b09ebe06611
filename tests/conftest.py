import pytest

from autopilot.model import load_model
from plant.airframe import load_airframe


@pytest.fixture(scope="session")
def airframe():
    return load_airframe()


@pytest.fixture(scope="session")
def vehicle_model():
    """The autopilot's model of the ST-450 (equal in value to ``airframe``)."""
    return load_model()
