import pytest

from bbmujoco.params import BallBeamParams


@pytest.fixture(scope="session")
def params() -> BallBeamParams:
    return BallBeamParams()
