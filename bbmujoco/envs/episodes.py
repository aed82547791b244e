"""Random-action episodes: the environment's robustness check (a test runs a few, a script all).

Each episode starts with the ball at rest at a position drawn over the whole beam, and each
step's action is drawn uniformly from the action space; everything is seeded. The summary
counts what must never happen: a non-finite observation, one outside the observation
space, a ball off the beam in an episode that did not end ``terminated`` (or the reverse).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np

from bbmujoco.envs.options import ENV_ID
from bbmujoco.simulation.sensors import CONTROL_PERIOD

#: Initial ball positions are drawn over this share of the beam.
START = (0.02, 0.98)


@dataclass(frozen=True)
class EpisodeSummary:
    """What :func:`random_episodes` saw.

    Attributes
    ----------
    episodes, steps : int
        Episodes run and steps taken in all.
    terminated, truncated : int
        Episodes that ended with the ball off the beam, and by the time limit.
    non_finite : int
        Observations with a NaN or an infinity (must be 0).
    outside_space : int
        Observations outside the observation space (must be 0).
    wrong_ends : int
        Steps whose ``terminated`` disagrees with the ball being off the beam (must be 0).
    seconds : float
        Wall-clock time, s.
    """

    episodes: int
    steps: int
    terminated: int
    truncated: int
    non_finite: int
    outside_space: int
    wrong_ends: int
    seconds: float

    @property
    def clean(self) -> bool:
        """Nothing that must not happen happened."""
        return self.non_finite == self.outside_space == self.wrong_ends == 0


def random_episodes(
    episodes: int, *, seed: int = 0, duration: float = 5.0, **options: Any
) -> EpisodeSummary:
    """Run ``episodes`` random-action episodes of ``duration`` s on the registered env.

    ``options`` go to ``gymnasium.make`` (the env's options, at its 100 Hz control); the
    time limit truncates each episode after ``duration`` s. Episode ``i`` is reset with
    seed ``seed + i``; the actions come from the action space seeded with ``seed``.
    """
    start = time.perf_counter()
    steps = round(duration / CONTROL_PERIOD)
    env = gymnasium.make(ENV_ID, max_episode_steps=steps, **options)
    space, L = env.observation_space, env.unwrapped.options.params.beam_length
    env.action_space.seed(seed)
    starts = np.random.default_rng(seed).uniform(START[0] * L, START[1] * L, episodes)
    counts = dict.fromkeys(("steps", "terminated", "truncated", "non_finite", "outside"), 0)
    wrong = 0

    def look(observation: np.ndarray) -> None:
        counts["non_finite"] += not np.all(np.isfinite(observation))
        counts["outside"] += not space.contains(observation)

    for i in range(episodes):
        observation, info = env.reset(seed=seed + i, options={"r0": float(starts[i])})
        look(observation)
        terminated = truncated = False
        while not (terminated or truncated):
            action = env.action_space.sample()
            observation, _, terminated, truncated, info = env.step(action)
            look(observation)
            counts["steps"] += 1
            r = info["state"][2]
            wrong += terminated != (not 0.0 <= r <= L or math.isnan(r))
        counts["terminated"] += terminated
        counts["truncated"] += truncated and not terminated
    env.close()
    return EpisodeSummary(
        episodes=episodes,
        steps=counts["steps"],
        terminated=counts["terminated"],
        truncated=counts["truncated"],
        non_finite=counts["non_finite"],
        outside_space=counts["outside"],
        wrong_ends=wrong,
        seconds=time.perf_counter() - start,
    )
