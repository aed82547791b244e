"""The live server's message checks and its pacing: fast, no server, no browser."""

import json
import math

import pytest

from bbmujoco.live.messages import Command, Limits, MessageError, parse
from bbmujoco.live.pacing import MAX_CATCH_UP, Pacer

LIMITS = Limits(1.0, ("lqr", "lqg", "tvlqr"), ("true", "kalman"), 1.0)


def _parse(message: object) -> Command:
    return parse(json.dumps(message), LIMITS)


def test_good_messages_become_commands():
    assert _parse({"type": "reference", "r": 0.7}) == Command("reference", 0.7)
    assert _parse({"type": "reference", "r": 1}) == Command("reference", 1.0)  # an end
    assert _parse({"type": "controller", "name": "tvlqr"}) == Command("controller", ("tvlqr", None))
    assert _parse({"type": "controller", "name": "lqg", "estimator": "kalman"}).value == (
        "lqg",
        "kalman",
    )
    assert _parse({"type": "noise", "value": 0.01}) == Command("noise", 0.01)
    assert _parse({"type": "nudge", "dv": -0.05}) == Command("nudge", -0.05)
    assert _parse({"type": "pause", "paused": True}) == Command("pause", True)
    assert _parse({"type": "record", "on": False}) == Command("record", False)
    assert _parse({"type": "speed", "value": 0.5}) == Command("speed", 0.5)
    assert _parse({"type": "reset"}) == Command("reset", None)


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ('{"type": "reference", "r": 1.2}', "on the beam"),
        ('{"type": "reference", "r": -0.01}', "on the beam"),
        ('{"type": "reference", "r": NaN}', "finite"),
        ('{"type": "reference", "r": Infinity}', "finite"),
        ('{"type": "reference", "r": null}', "number"),
        ('{"type": "reference", "r": "0.5"}', "number"),
        ('{"type": "reference", "r": true}', "number"),
        ('{"type": "reference"}', "number"),
        ('{"type": "controller", "name": "pid"}', "unknown controller 'pid'"),
        ('{"type": "controller", "name": "lqr", "estimator": "luenberger"}', "unknown estimator"),
        ('{"type": "noise", "value": 2}', "noise must be in"),
        ('{"type": "nudge", "dv": 0}', "nudge"),
        ('{"type": "nudge", "dv": 5}', "nudge"),
        ('{"type": "speed", "value": 3}', "speed must be one of"),
        ('{"type": "pause", "paused": 1}', "true or false"),
        ('{"type": "teleport"}', "unknown message type"),
        ('{"r": 0.5}', "unknown message type"),
        ("[1, 2]", "not a JSON object"),
        ('"reference"', "not a JSON object"),
        ("{reference: 0.5}", "not JSON"),
        ("", "not JSON"),
        ("[" * 100_000, "longer than"),
        ('{"type": {"reference": 0.5}}', "unknown message type"),
        ('{"type": ["reset"]}', "unknown message type"),
    ],
)
def test_bad_messages_are_refused_in_one_line(text, says):
    with pytest.raises(MessageError) as refused:
        parse(text, LIMITS)
    assert says in str(refused.value) and "\n" not in str(refused.value)


def test_binary_messages_are_refused():
    with pytest.raises(MessageError, match="not binary"):
        parse(b'{"type": "reset"}', LIMITS)


class FakeClock:
    """A wall clock that moves only when slept on or told to."""

    def __init__(self) -> None:
        self.now = 100.0
        self.slept: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.slept.append(seconds)
        self.now += seconds


def test_on_time_periods_sleep_to_their_deadlines_and_none_is_late():
    clock = FakeClock()
    pacer = Pacer(0.01, clock, clock.sleep)
    pacer.restart()
    for _ in range(100):
        clock.now += 0.002  # the period's work
        pacer.wait()
    assert pacer.periods == 100 and pacer.late == 0 and pacer.worst_lag == 0.0
    assert clock.slept == pytest.approx([0.008] * 100)
    assert pacer.real_time_factor == pytest.approx(1.0)


def test_the_recent_worst_lag_is_read_while_the_loop_appends_to_the_log():
    """The server reads the late periods' log while the loop's thread appends to it (a
    loaded machine's live server died of "deque mutated during iteration"): an append in
    the middle of the read, made here by the log's own comparison, breaks nothing."""
    pacer = Pacer(0.01)

    class AppendsWhenCompared(int):
        def __gt__(self, other: object) -> bool:
            pacer._late_log.append((pacer.periods, 0.001))  # the loop, mid-read
            return int(self) > other

    pacer.periods = 10
    pacer._late_log.extend([(AppendsWhenCompared(9), 0.004), (10, 0.002)])
    assert pacer.recent_worst(5) == pytest.approx(0.004)


def test_a_late_period_is_counted_with_its_lag_and_the_loop_catches_up():
    clock = FakeClock()
    pacer = Pacer(0.01, clock, clock.sleep)
    pacer.restart()
    clock.now += 0.025  # one slow period: 15 ms past its deadline
    assert pacer.wait() == pytest.approx(0.015)
    clock.now += 0.001  # the next one starts at once and is 6 ms late still
    assert pacer.wait() == pytest.approx(0.006)
    clock.now += 0.001  # caught up: on time, sleeps to its deadline
    assert pacer.wait() < 0
    assert pacer.late == 2 and pacer.worst_lag == pytest.approx(0.015)
    assert pacer.recent_worst(2) == pytest.approx(0.006)  # the last two: one late, 6 ms
    assert pacer.recent_worst(3) == pytest.approx(0.015)
    assert pacer.dropped == 0.0


def test_a_loop_far_behind_drops_the_lost_time_instead_of_racing():
    clock = FakeClock()
    pacer = Pacer(0.01, clock, clock.sleep)
    pacer.restart()
    clock.now += 0.5  # half a second stalled
    lag = pacer.wait()
    assert lag > MAX_CATCH_UP and pacer.dropped == pytest.approx(lag)
    clock.now += 0.001
    assert pacer.wait() < 0  # the deadlines start anew from the stall's end
    assert pacer.late == 1


def test_speed_and_pause_move_the_deadlines():
    clock = FakeClock()
    pacer = Pacer(0.01, clock, clock.sleep)
    pacer.restart(speed=2.0)
    clock.now += 0.001
    pacer.wait()
    assert clock.slept[-1] == pytest.approx(0.004)  # 5 ms of wall time a period
    pacer.pause()
    clock.now += 60.0  # paused a minute: neither late nor counted in the factor
    pacer.restart(speed=1.0)
    clock.now += 0.001
    assert pacer.wait() < 0 and pacer.late == 0
    assert pacer.real_time_factor == pytest.approx(0.02 / 0.015)
    assert math.isfinite(pacer.real_time_factor)
