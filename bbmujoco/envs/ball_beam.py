"""``BallBeamEnv``: the MuJoCo machine as a Gymnasium environment (docs/env.md).

The beam is driven as the rig drives it: a voltage into the DC motor, through the gearbox
and the four-bar linkage, with the rig's delayed, quantized sensors and its motor noise.
One step is one control period (10 ms, ten 1 ms physics steps), run by the same
:class:`~bbmujoco.simulation.stepper.LoopStepper` as
:func:`~bbmujoco.simulation.loop.simulate`, so a controller gives the same trajectory
through either.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import EnvSpec
from numpy.typing import NDArray

from bbmujoco.analysis.metrics import tracking_cost
from bbmujoco.envs.options import (
    ENV_ID,
    EPISODE_STEPS,
    RANDOM,
    EnvOptions,
    env_options,
    episode_options,
)
from bbmujoco.envs.randomize import draw_machine
from bbmujoco.envs.references import LEVELS, ReferenceCursor, fixed, random_steps
from bbmujoco.errors import UserError
from bbmujoco.machine.analytic import on_beam
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.rendering.replay import Replayer, check_video_options
from bbmujoco.simulation.mujoco_plant import MujocoPlant
from bbmujoco.simulation.plant import steps_per
from bbmujoco.simulation.stepper import LoopStepper

#: The observation box's envelope. The gear may turn round and round (the linkage repeats
#: every turn): 32 turns is more than 8 s at the full 4 V's no-load speed (about 24 rad/s).
THETA_BOUND = 64.0 * math.pi  # rad
THETA_DOT_BOUND = 200.0  # rad/s
R_DOT_BOUND = 20.0  # m/s
#: A ball position (true or measured) lies within this many beam lengths beyond either end
#: (an episode ends in the period the ball leaves the beam).
R_MARGIN = 1.0
#: Drawn machines (``randomize``) an environment keeps compiled for a draw that comes again.
DRAWN_KEPT = 64


def _box(low: list[float], high: list[float]) -> spaces.Box:
    return spaces.Box(np.array(low), np.array(high), dtype=np.float64)


class BallBeamEnv(gym.Env[NDArray[np.float64], NDArray[np.float32]]):
    """The ball and beam on MuJoCo physics, 100 Hz control on the 1 kHz physics.

    Parameters
    ----------
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: :meth:`render` returns a frame of the scene (the project's
        renderer, :class:`~bbmujoco.rendering.replay.Replayer`).
    **options
        Checked by :func:`~bbmujoco.envs.options.env_options` (unknown keys refused):
        ``rig`` (the preset, ``"report"``, default, or ``"bb01"``), ``params`` (a TOML file
        of overrides of the rig's values, or a BallBeamParams), ``randomize`` (draw a machine
        about them at each reset, flaws included; default False), ``noise`` (motor noise, a
        fraction of the rated voltage, default 0), ``sensors`` (a SensorConfig or a dict of
        its fields), ``observe`` (``"sensors"``, default, or ``"state"``), ``motor``
        (``"callback"``, default, or ``"native"``), ``r0`` (initial ball position, m;
        default: uniform over 0.2-0.8 of the beam per episode), ``reference`` (a position
        in m, ``"random"``, default, or ``(r, t)`` pairs from t = 0, or a Reference),
        ``failure_penalty`` (default :data:`~bbmujoco.envs.options.FAILURE_COST`),
        ``width``, ``height``, ``camera`` (rendering).

    Notes
    -----
    Action: a float32 Box of shape (1,) in [-1, 1], times the rated voltage (4 V); outside
    it the voltage saturates; another shape, a non-number or a non-finite action is refused
    (:class:`~bbmujoco.errors.UserError`). Observation (float64):
    ``[encoder, ultrasonic, fresh, r_ref]`` with ``observe="sensors"`` (rad, m, 1.0 if the
    ultrasonic reading arrived this instant else 0.0 and the last one held, m),
    ``[theta, theta_dot, r, r_dot, r_ref]`` with ``observe="state"``. Reward of a step:
    ``-(W_R (r - r_ref)^2 + W_U u^2)`` at the instant the voltage ``u`` is applied (the
    score's per-step cost), minus ``failure_penalty`` when the ball leaves the beam, which
    terminates the episode.
    ``info``: ``state`` (true, unwrapped), ``voltage`` (applied over the step, V, noise
    excluded), ``time`` (s), ``loop_gap`` (m), ``friction`` (|f_t| / f_n the ball uses).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, render_mode: str | None = None, **options: Any) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise UserError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.options: EnvOptions = env_options(**options)
        o = self.options
        p = o.params
        self.render_mode = render_mode
        if render_mode is not None:
            check_video_options(p, self.metadata["render_fps"], (o.width, o.height), o.camera)
        self.plant = MujocoPlant(p, motor=o.motor)
        self.period = o.sensors.control_period
        steps_per(self.period, self.plant.timestep)  # a whole number of physics steps
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.period)}
        #: V per unit of action: the rated voltage, also the saturation
        self.voltage_scale = p.rated_voltage
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        L = p.beam_length
        r_low, r_high = -R_MARGIN * L, (1.0 + R_MARGIN) * L
        if o.observe == "sensors":
            self.observation_space = _box(
                [-THETA_BOUND, r_low, 0.0, 0.0], [THETA_BOUND, r_high, 1.0, L]
            )
        else:
            self.observation_space = _box(
                [-THETA_BOUND, -THETA_DOT_BOUND, r_low, -R_DOT_BOUND, 0.0],
                [THETA_BOUND, THETA_DOT_BOUND, r_high, R_DOT_BOUND, L],
            )
        self._sensors_observed = o.observe == "sensors"
        self._stepper: LoopStepper | None = None
        self._drawn: dict[BallBeamParams, MujocoPlant] = {}  # drawn machines, oldest first
        self._reference: ReferenceCursor | None = None  # set by reset()
        self._r_ref = math.nan
        self._ultrasonic = math.nan  # the last ultrasonic reading, m
        self._replayer: Replayer | None = None
        # what remakes this env (gymnasium.make replaces it with the registered one's copy)
        self.spec = EnvSpec(
            id=ENV_ID,
            entry_point=f"{__name__}:{type(self).__name__}",
            max_episode_steps=EPISODE_STEPS,
            kwargs={"render_mode": render_mode, **options},
        )

    # --- the episode ---------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Start an episode: the ball at rest at ``r0`` on the level beam, at t = 0.

        ``options`` may set ``r0`` and ``reference`` for this episode. With ``seed``, the
        episode (initial position, reference, noise, sensor errors) is a function of it.
        """
        super().reset(seed=seed)
        o = episode_options(self.options, options)
        rng, L = self.np_random, o.params.beam_length
        sensors = o.sensors
        if o.randomize:  # a new machine, then the episode's draws, all from np_random
            drawn = draw_machine(o.params, rng)
            self.plant = self._drawn_plant(drawn)
            sensors = dataclasses.replace(
                sensors,
                dropout_rate=drawn.sensor_dropout_rate,
                outlier_rate=drawn.sensor_outlier_rate,
            )
        r0 = o.r0 if o.r0 is not None else float(rng.uniform(LEVELS[0] * L, LEVELS[1] * L))
        self._reference = random_steps(rng, L) if o.reference == RANDOM else fixed(o.reference)
        x0 = [0.0, 0.0, r0, 0.0]
        self._stepper = LoopStepper(
            self.plant,
            x0,
            rng,
            noise=o.noise,
            saturation=self.voltage_scale,
            sensors=sensors,
        )
        # at x0 under 0 V until the first action, which resets it under its voltage
        self.plant.reset(x0, 0.0)
        self._r_ref = self._reference.at(0.0)
        return self._observe(), self._info(0.0)

    def _drawn_plant(self, p: BallBeamParams) -> MujocoPlant:
        """The plant of drawn machine ``p``: compiled once, kept for :data:`DRAWN_KEPT` draws.

        A training iteration draws each of its machines once for every perturbed policy
        (the same seeds); a plant is reset whole at each episode, so keeping it changes
        nothing but the compile.
        """
        plant = self._drawn.pop(p, None) or MujocoPlant(p, motor=self.options.motor)
        self._drawn[p] = plant  # the most recent last
        if len(self._drawn) > DRAWN_KEPT:
            del self._drawn[next(iter(self._drawn))]
        return plant

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float64], float, bool, bool, dict[str, Any]]:
        """Hold ``action`` x the rated voltage (saturated) over one control period."""
        stepper = self._stepper
        if stepper is None:
            raise UserError("call reset() before step()")
        a = self._voltage_fraction(action)
        r_now, r_ref = stepper.state.item(2), self._r_ref
        u = stepper.hold(a * self.voltage_scale)
        cost = float(tracking_cost(r_now, r_ref, u))
        r = stepper.advance().item(2)
        self._r_ref = self._reference.at(stepper.k * self.period)
        off = not on_beam(self.options.params, r)
        reward = -cost - (self.options.failure_penalty if off else 0.0)
        return self._observe(), float(reward), off, False, self._info(u)

    @staticmethod
    def _voltage_fraction(action: NDArray[np.float32]) -> float:
        """The one number of ``action``: refuse another shape, a non-number or a non-finite."""
        a = np.asarray(action)
        if a.shape != (1,) or a.dtype.kind not in "fiu":
            raise UserError(
                f"the action must be an array of one real number, shape (1,), "
                f"got shape {a.shape} of {a.dtype}"
            )
        value = float(a[0])
        if not math.isfinite(value):
            raise UserError(f"the action must be finite, got {value}")
        return value

    def _observe(self) -> NDArray[np.float64]:
        stepper = self._stepper
        if self._sensors_observed:
            r_reading = stepper.r_reading
            fresh = r_reading is not None
            if fresh:
                self._ultrasonic = r_reading
            return np.array([stepper.theta_reading, self._ultrasonic, float(fresh), self._r_ref])
        theta, theta_dot, r, r_dot = stepper.state.tolist()
        return np.array([theta, theta_dot, r, r_dot, self._r_ref])

    def _info(self, voltage: float) -> dict[str, Any]:
        plant = self.plant
        return {
            "state": self._stepper.state.copy(),
            "voltage": voltage,
            "time": self._stepper.k * self.period,
            "loop_gap": plant.loop_gap(),
            "friction": plant.contact_friction(),
        }

    # --- rendering -------------------------------------------------------------------------
    def render(self) -> NDArray[np.uint8] | None:
        """A frame of the machine now (``render_mode="rgb_array"``), (H, W, 3) uint8."""
        if self.render_mode is None:
            return None
        stepper = self._stepper
        if stepper is None:
            raise UserError("call reset() before render()")
        if self._replayer is None:
            o = self.options
            self._replayer = Replayer(o.params, o.width, o.height, o.camera)
        theta, _, r, _ = stepper.state.tolist()
        t = stepper.k * self.period
        text = (
            "t\nr\nr_ref\nV",
            f"{t:6.2f} s\n{r:.3f} m\n{self._r_ref:.3f} m\n{stepper.voltage:+.2f} V",
        )
        return self._replayer.frame(theta, r, self._r_ref, text)

    def close(self) -> None:
        """Free the renderer's OpenGL context (if one was opened); closing twice is fine."""
        if self._replayer is not None:
            self._replayer.close()
            self._replayer = None
