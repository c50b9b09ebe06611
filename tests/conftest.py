import pytest

from plant.airframe import load_airframe


@pytest.fixture(scope="session")
def airframe():
    return load_airframe()
