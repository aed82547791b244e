import pytest

from bbmujoco.machine.params import BallBeamParams


@pytest.fixture(scope="session")
def params() -> BallBeamParams:
    return BallBeamParams()
