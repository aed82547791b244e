"""The benchmark's J of a policy on the tracking suite, as ``score`` computes it."""

from __future__ import annotations

import numpy as np

from bbmujoco.analysis.benchmark.suite import run_on, suite
from bbmujoco.analysis.metrics import failure_rule, run_metrics
from bbmujoco.learning.policy import LearnedPolicy, LinearPolicy
from bbmujoco.machine.params import load_params
from bbmujoco.simulation.models import make_plant


def suite_J(policy: LinearPolicy, rig: str) -> tuple[float, float, bool]:
    """J of ``policy`` on ``rig``'s suite on MuJoCo: (mean, mean without noise, bounded).

    Bounded: every case kept the ball on the beam and the gear inside 90 degrees.
    """
    p = load_params(None, rig=rig)
    plant, controller, rule = make_plant("mujoco", p), LearnedPolicy(policy), failure_rule(rig, p)
    cases = suite(p.beam_length)
    metrics = [run_metrics(run_on(c, plant, controller), c.window, rule) for c in cases]
    J = np.array([m.J for m in metrics])
    quiet = np.array([c.noise == 0 for c in cases])
    return float(J.mean()), float(J[quiet].mean()), all(m.bounded for m in metrics)
