"""Augmented Random Search, the paper's V2-t (Mania, Guy and Recht, NeurIPS 2018).

A linear policy on normalized features (:mod:`~bbmujoco.learning.policy`). Each iteration
draws ``directions`` perturbations delta_k of the gains and ``episodes`` episode seeds (each
a machine, a start, a reference, noise), and runs every policy gains +- nu delta_k on every
one of those episodes; a policy's reward is its mean over them. The ``top`` directions by
max(r+, r-) step the gains by alpha / (top sigma_R) sum (r+ - r-) delta_k, sigma_R the
standard deviation of their 2 top rewards. The features' running standard deviation (V2's
normalization, without its mean: docs/ars.md) is updated with every instant the
iteration's episodes saw. A reward is
minus the episode's J (:class:`~bbmujoco.learning.rollout.Episodes`), so learning targets
what the benchmark scores.

Everything comes from one generator seeded with the seed, and the episodes' results do not
depend on how they are split over workers, so a seed gives the same policy bit for bit.
After every iteration the iterate's digest (SHA-256 of its gains and standard deviations) is
recorded: a retraining is checked against them.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields

import numpy as np
from numpy.typing import NDArray

from bbmujoco.learning.policy import FEATURES, LinearPolicy, feature_scale
from bbmujoco.learning.rollout import Episodes, make_env, physics_steps, rollout
from bbmujoco.workers import in_order


@dataclass(frozen=True)
class ArsSettings:
    """The training's settings (docs/ars.md#the-algorithm-and-its-settings).

    Attributes
    ----------
    iterations : int
        Updates of the gains.
    directions : int
        Perturbation directions per iteration.
    episodes : int
        Episodes per iteration on which every perturbed policy runs (common random numbers:
        the directions are told apart by what they do, not by the luck of their episode).
    top : int
        Directions kept for the update (b).
    step, final_step : float
        Step size alpha at the first iteration and at the last (linear in between).
    noise : float
        Perturbation size nu, in gains (fractions of the rated voltage per normalized unit).
    periods : int
        Control periods per episode.
    eval_every : int
        Iterations between two points of the learning curve (0: none).
    warm_start : bool
        Start from the built-in ``lqr``'s gains written on the features
        (:func:`lqr_gains`), the features' statistics seeded by its own episodes; False:
        from zero gains and no statistics.
    """

    iterations: int = 6
    directions: int = 8
    episodes: int = 4
    top: int = 4
    step: float = 0.01
    final_step: float = 0.005
    noise: float = 0.01
    periods: int = 800
    eval_every: int = 2
    warm_start: bool = True


@dataclass
class Training:
    """A training's result: the policy and its record.

    Attributes
    ----------
    policy : LinearPolicy
        The shipped iterate: of those the learning curve scored, the one with the lowest
        J on the suite among those bounded on every case if any is (the last iterate
        without a curve); its ``meta["iteration"]``.
    digests : list of str
        The digest of the iterate after each iteration.
    curve : list of (iteration, env steps, J, J_quiet, bounded)
        The learning curve: physics steps so far, the suite's mean J over every case and
        over those without noise, and 1.0 if every case stayed bounded, else 0.0.
    episode_J : list of float
        Each iteration's mean J over its episodes.
    env_steps : int
        Physics steps of all the episodes.
    wall_time : float
        The training's wall time, s (the curve's evaluations excluded).
    """

    policy: LinearPolicy
    digests: list[str] = field(default_factory=list)
    curve: list[tuple[int, int, float, float, float]] = field(default_factory=list)
    episode_J: list[float] = field(default_factory=list)
    env_steps: int = 0
    wall_time: float = 0.0


def digest(gains: NDArray[np.float64], std: NDArray[np.float64]) -> str:
    """SHA-256 of an iterate's arrays (float64 bytes, in order)."""
    h = hashlib.sha256()
    for a in (gains, std):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


class RunningStats:
    """The features' running standard deviation, from sums over instants."""

    def __init__(self, size: int) -> None:
        self.count = 0
        self.sums = np.zeros(size)
        self.squares = np.zeros(size)

    def add(self, episodes: Episodes) -> None:
        """Add every instant of ``episodes`` (summed in episode order)."""
        self.count += int(episodes.periods.sum())
        self.sums = self.sums + episodes.sums.sum(axis=0)
        self.squares = self.squares + episodes.squares.sum(axis=0)

    def std(self) -> NDArray[np.float64]:
        """The standard deviations; 1 before any instant."""
        if self.count == 0:
            return np.ones_like(self.sums)
        mean = self.sums / self.count
        return np.sqrt(np.maximum(self.squares / self.count - mean * mean, 0.0))


def _episodes(rig: str, seeds: list[int], gains, scale, periods: int, nthread: int) -> Episodes:
    """One worker's share of an iteration's episodes (a module-level task)."""
    return rollout(make_env(rig), seeds, gains, scale, periods, nthread)


def run_episodes(
    rig: str,
    seeds: list[int],
    gains: NDArray[np.float64],
    scale: NDArray[np.float64],
    periods: int,
    jobs: int = 1,
    scheduler: str | None = None,
) -> Episodes:
    """The episodes in ``jobs`` batched shares (workers, or Dask's), joined in order.

    With one job and no scheduler everything runs here, the batch on every core.
    """
    shares = 1 if jobs == 1 and scheduler is None else max(jobs, 1)
    bounds = np.linspace(0, len(seeds), shares + 1).round().astype(int)
    nthread = 0 if shares == 1 else 1
    tasks = [
        (rig, seeds[a:b], gains[a:b], scale, periods, nthread)
        for a, b in zip(bounds[:-1], bounds[1:], strict=True)
        if b > a
    ]
    parts = list(in_order(_episodes, tasks, jobs, "the ARS rollouts", scheduler))
    joined = {f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Episodes)}
    return Episodes(**joined)


def train(
    rig: str,
    seed: int,
    settings: ArsSettings = ArsSettings(),
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    evaluate: Callable[[LinearPolicy], tuple[float, float, bool]] | None = None,
    progress: Callable[[float], None] | None = None,
    until: int | None = None,
) -> Training:
    """Train a policy for ``rig`` from ``seed``; ``evaluate`` gives the curve's J.

    ``jobs``/``scheduler``: where the episodes run (:func:`run_episodes`); the result does
    not depend on them. ``until``: stop after that many iterations of the schedule
    (a retraining's first iterates, checked against the digests).
    """
    s = settings
    env = make_env(rig)
    rng = np.random.default_rng(seed)
    n = len(FEATURES)
    gains = np.zeros(n)
    stats = RunningStats(n)
    result = Training(policy=_policy(env, gains, stats.std(), s))
    if s.warm_start:
        raw = lqr_gains(rig) / env.voltage_scale  # per raw feature, a fraction of V_rated
        seeds = rng.integers(2**31, size=s.episodes).tolist()
        ones = np.ones(n)
        warm = run_episodes(
            rig, seeds, np.tile(raw, (len(seeds), 1)), ones, s.periods, jobs, scheduler
        )
        stats.add(warm)
        result.env_steps += physics_steps(warm, env)
        gains = raw * feature_scale(stats.std())  # the same law on normalized features
    spent = 0.0
    shipped: tuple[bool, float] | None = None  # the shipped iterate's rank: (unbounded, J)
    for it in range(s.iterations + 1):
        std = stats.std()
        scale = feature_scale(std)
        if evaluate is not None and s.eval_every and (it % s.eval_every == 0 or it == s.iterations):
            candidate = _policy(env, gains, std, s)
            J, J_quiet, bounded = evaluate(candidate)
            rank = (not bounded, J)
            if shipped is None or rank < shipped:
                shipped, result.policy = rank, candidate
                candidate.meta["iteration"] = it
            result.curve.append((it, result.env_steps, J, J_quiet, float(bounded)))
        if it == s.iterations or it == until:
            break
        start = time.perf_counter()
        deltas = rng.standard_normal((s.directions, n))
        seeds = rng.integers(2**31, size=s.episodes).tolist()
        trial = np.concatenate([gains + s.noise * deltas, gains - s.noise * deltas])
        episodes = run_episodes(
            rig, seeds * len(trial), np.repeat(trial, s.episodes, axis=0), scale, s.periods,
            jobs, scheduler,
        )
        rewards = -episodes.J.reshape(len(trial), s.episodes).mean(axis=1)
        plus, minus = rewards[: s.directions], rewards[s.directions :]
        best = np.argsort(-np.maximum(plus, minus), kind="stable")[: s.top]
        sigma = float(np.concatenate([plus[best], minus[best]]).std())
        if sigma > 0.0 and math.isfinite(sigma):
            step = (plus[best] - minus[best]) @ deltas[best]
            alpha = s.step + (s.final_step - s.step) * it / max(s.iterations - 1, 1)
            gains = gains + alpha / (s.top * sigma) * step
        stats.add(episodes)
        result.episode_J.append(float(episodes.J.mean()))
        result.env_steps += physics_steps(episodes, env)
        result.digests.append(digest(gains, stats.std()))
        spent += time.perf_counter() - start
        if progress is not None:
            progress((it + 1) / s.iterations)
    if not result.curve:
        result.policy = _policy(env, gains, stats.std(), s)
        result.policy.meta["iteration"] = s.iterations
    result.wall_time = spent
    return result


def lqr_gains(rig: str) -> NDArray[np.float64]:
    """The built-in ``lqr`` of ``rig``'s machine written on the raw features, V per unit.

    ``u = u0 - K (x - [0, 0, r_ref, 0])`` with the encoder's difference for θ̇, the last
    ball reading's error for r - r_ref and its rate between readings for ṙ, and u0 on the
    bias: ``[-K_θ, -K_θ̇, -K_r, -K_ṙ, 0, u0]``.
    """
    from bbmujoco.analysis import catalog
    from bbmujoco.machine.params import load_params
    from bbmujoco.simulation.models import make_plant

    lqr = catalog.build("lqr", make_plant("mujoco", load_params(None, rig=rig)), "true")
    return np.concatenate([-lqr.K, [0.0, lqr.u0]])


def save(training: Training, rig: str, seed: int, path) -> None:
    """Write the trained policy and its record to ``path`` (.npz, :meth:`LinearPolicy.load`)."""
    training.policy.save(
        path,
        {
            "digests": np.array(training.digests),
            "curve": np.array(training.curve, dtype=float).reshape(-1, 5),
            "episode_J": np.array(training.episode_J),
            "settings": np.array(json.dumps(training.policy.meta["settings"])),
            "iteration": np.array(training.policy.meta["iteration"]),
            "rig": np.array(rig),
            "seed": np.array(seed),
            "env_steps": np.array(training.env_steps),
            "wall_time": np.array(training.wall_time),
        },
    )


def settings_of(policy: LinearPolicy) -> ArsSettings:
    """The settings a loaded policy was trained with."""
    return ArsSettings(**json.loads(str(policy.meta["settings"])))


def _policy(env, gains, std, s: ArsSettings) -> LinearPolicy:
    return LinearPolicy(
        gains=gains,
        std=std,
        period=env.period,
        ball_period=env.options.sensors.ultrasonic_period,
        centre=0.5 * env.options.params.beam_length,
        rated_voltage=env.voltage_scale,
        meta={"settings": asdict(s)},
    )

