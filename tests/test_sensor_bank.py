"""The sensor bank reads many runs at once exactly as each run's own sensor model does."""

import math

import numpy as np
import pytest

from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.sensors import SensorBank, SensorConfig, SensorModel

RUNS, INSTANTS = 5, 400


def _models(config: SensorConfig, p: BallBeamParams) -> list[SensorModel]:
    return [SensorModel(p, config, np.random.default_rng([7, i])) for i in range(RUNS)]


@pytest.mark.parametrize(
    "sensor, flaws",
    [("ultrasonic", {}), ("ultrasonic", {"dropout_rate": 0.2, "outlier_rate": 0.1}),
     ("analog", {"dropout_rate": 0.2, "outlier_rate": 0.1})],
)  # fmt: skip
def test_the_bank_reads_each_run_as_its_own_model(sensor, flaws):
    """Delays, periods, dropouts and outliers; runs that stop reading stop drawing."""
    p = BallBeamParams(ball_sensor=sensor, ball_sensor_noise=1e-3)
    config = SensorConfig(**{**vars(SensorConfig.for_params(p)), **flaws})
    rng = np.random.default_rng(1)
    theta = np.cumsum(rng.normal(0.0, 0.01, (INSTANTS, RUNS)), axis=0)  # zero crossings too
    r = 0.5 + np.cumsum(rng.normal(0.0, 1e-3, (INSTANTS, RUNS)), axis=0)
    stops = [INSTANTS, INSTANTS, 150, 40, INSTANTS]  # the instant after which a run is dead
    alone, together = _models(config, p), _models(config, p)
    histories = [[float(r[0, i])] for i in range(RUNS)]
    bank = SensorBank(together, histories, INSTANTS)
    compared = 0
    for k in range(1, INSTANTS):
        runs = np.array([k <= stop for stop in stops])
        encoder, ball = bank.read(theta[k], r[k], runs)
        for i in np.flatnonzero(runs):
            histories[i].append(float(r[k, i]))
            want_encoder, want_ball = alone[i].read(k, float(theta[k, i]), histories[i])
            assert encoder[i] == want_encoder and math.copysign(1, encoder[i]) == math.copysign(
                1, want_encoder
            )
            assert (math.isnan(ball[i]) and want_ball is None) or ball[i] == want_ball
            compared += want_ball is not None
        assert np.isnan(ball[~runs]).all()
    assert compared > 50
    # a dead run's generator was left where it stopped: it draws on as its model would
    assert together[3].rng.uniform() == alone[3].rng.uniform()


def test_a_bank_of_runs_at_different_instants_is_refused():
    p = BallBeamParams()
    models = _models(SensorConfig.for_params(p), p)[:2]
    with pytest.raises(ValueError, match="the same instants"):
        SensorBank(models, [[0.5], [0.5, 0.5]], 10)
