"""The sensor bank reads many runs at once exactly as each run's own sensor model does."""

import math

import numpy as np
import pytest

from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.sensors import (
    DROPPED,
    MEASURED,
    OUTLIER,
    SensorBank,
    SensorConfig,
    SensorModel,
)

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
    # the readings were drawn ahead: a generator is left where its model, read to the end
    # alone, leaves its own
    for k in range(stops[3] + 1, INSTANTS + 1):  # the bank drew for INSTANTS instants on
        alone[3].ball(k, histories[3] + [0.5] * (k + 1 - len(histories[3])))
    assert together[3].rng.uniform() == alone[3].rng.uniform()


def test_a_drawn_reading_is_the_one_the_model_draws_at_its_turn():
    """``ball_draws`` consumes the generator as ``ball`` does, one reading due at a time."""
    p = BallBeamParams(ball_sensor="analog", ball_sensor_noise=1e-3)
    config = SensorConfig(**{**vars(SensorConfig.for_params(p)), "dropout_rate": 0.3})
    ahead, one_by_one = _models(config, p)[:2]
    one_by_one.rng = np.random.default_rng([7, 0])  # the same stream as ahead's
    draws = ahead.ball_draws(50)
    readings = [one_by_one.ball(k, [0.25] * (k + 1)) for k in range(50)]
    assert [r is None for r in readings] == (draws[:, 0] == DROPPED).tolist()
    assert 5 < sum(r is None for r in readings) < 30
    measured = [r for r in readings if r is not None]
    assert (
        measured
        == (0.25 + draws[draws[:, 0] == MEASURED, 1] + draws[draws[:, 0] == MEASURED, 2]).tolist()
    )


def test_a_bank_of_runs_at_different_instants_is_refused():
    p = BallBeamParams()
    models = _models(SensorConfig.for_params(p), p)[:2]
    with pytest.raises(ValueError, match="the same instants"):
        SensorBank(models, [[0.5], [0.5, 0.5]], 10)


def test_the_draws_are_numpys_uniform_and_normal_written_out():
    """The sensor draws ``uniform(low, high)`` and ``normal(0, s)`` as numpy computes them:
    the very numbers of the calls, for every draw of a long mixed stream."""
    p = BallBeamParams(ball_sensor="analog", ball_sensor_noise=1e-3)
    flaws = {"dropout_rate": 0.2, "outlier_rate": 0.1, "ultrasonic_error_fraction": 0.02}
    model = SensorModel(p, SensorConfig(**{**vars(SensorConfig.for_params(p)), **flaws}), None)
    model.rng = np.random.default_rng(11)
    reference, hw, c = np.random.default_rng(11), model.half_width, model.config
    for kind, a, b in model.ball_draws(20_000).tolist():
        if reference.uniform() < c.dropout_rate:
            assert kind == DROPPED
        elif reference.uniform() < c.outlier_rate:
            assert (kind, a) == (OUTLIER, reference.uniform(0.0, p.beam_length))
        else:
            assert (kind, a) == (MEASURED, reference.uniform(-hw, hw))
            assert b == reference.normal(0.0, c.ball_noise)
