"""The machine as a Gymnasium environment: ``bbmujoco/BallBeam-v0`` (docs/env.md).

Importing this package registers the environment; it needs the ``gym`` extra
(``pip install bbmujoco[gym]``), which the rest of the package does not::

    import gymnasium
    import bbmujoco.envs  # registers bbmujoco/BallBeam-v0

    env = gymnasium.make("bbmujoco/BallBeam-v0", render_mode="rgb_array")

:class:`ControllerPolicy` runs any :class:`controllers.Controller` as a policy in it.
"""

try:
    import gymnasium
except ImportError as exc:  # the optional extra is missing: say how to get it
    raise ImportError("bbmujoco.envs needs Gymnasium: pip install 'bbmujoco[gym]'") from exc

from bbmujoco.envs.adapter import ControllerPolicy
from bbmujoco.envs.ball_beam import BallBeamEnv
from bbmujoco.envs.options import ENV_ID, EPISODE_STEPS

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="bbmujoco.envs.ball_beam:BallBeamEnv",
        max_episode_steps=EPISODE_STEPS,
    )

__all__ = ["ENV_ID", "BallBeamEnv", "ControllerPolicy"]
