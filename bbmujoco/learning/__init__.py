"""Learned control: a linear policy trained by Augmented Random Search (docs/ars.md).

* :mod:`~bbmujoco.learning.policy`: the policy, its features of the sensors' readings, its
  file and the :class:`~controllers.Controller` that runs it (what ``score ars`` runs);
* :mod:`~bbmujoco.learning.rollout`: episodes of the Gymnasium environment stepped in lock
  step on ``mujoco.batch``, one per perturbed policy;
* :mod:`~bbmujoco.learning.ars`: the training loop (the paper's V2-t);
* :mod:`~bbmujoco.learning.evaluation`: the benchmark's J of an iterate, for the curve.

Nothing is imported here: the policy module sits below the benchmark (the catalog loads
it) and must not pull in the trainer, which needs Gymnasium.
"""
