"""The DC motor as MuJoCo actuators: our Python callback actuator and MuJoCo's native dcmotor.

Both give the report's motor law at the gear, ``T = eta eta_m km (V - ke theta_dot) / RM``
(eta the gearbox's efficiency, eta_m the motor's: 1 on the report's rig). The viscous damping
at the load (Quanser's Beq) and the drive's Coulomb friction are the gear hinge's
``damping`` and ``frictionloss`` (:func:`bbmujoco.machine.model.build_spec`), the same for
both motors.

* ``callback``: a fixed-gain actuator (``gainprm[0] = eta eta_m km / RM``) whose bias, the
  back-EMF term ``-eta eta_m km ke theta_dot / RM``, is our Python bias callback. Its
  constants live in the model itself (``biasprm = [-eta eta_m km ke / RM, USER_TAG]``, the
  tag marking the actuator as ours). The callback installed by :func:`install_callbacks` is
  process-global; it reads everything from the model it is handed, so any number of models
  can share it, and it hands actuators that are not ours to whatever bias callback was
  installed before. The gain needs no callback: a fixed gain is the same number, and MuJoCo's
  ``implicitfast`` integrator treats a fixed gain and a user bias alike, explicitly. Only the
  bias's call is paid each step (one Python call, not two: about half the cost).
* ``native``: MuJoCo's ``<dcmotor>``. It has no efficiency and uses
  ``K (V - K omega) / R``, so we set K = ke and fold eta eta_m into
  R_eff = RM ke / (eta eta_m km) = ke / kv.
  Python callbacks cannot run in threaded rollouts (``mujoco.batch``); this one can.

MuJoCo refuses to compile a model while a Python actuator callback is installed, so model
building runs inside :func:`callbacks_suspended`.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator

import mujoco
import numpy as np

from bbmujoco.machine.params import BallBeamParams

MOTORS = ("callback", "native")
USER_TAG = 5413.0  # marks our callback actuators in actuator_biasprm[:, 1]

_lock = threading.Lock()
_previous_bias: Callable | None = None  # the bias callback installed before ours
_installed = False


def _bias(m: mujoco.MjModel, d: mujoco.MjData, actuator_id: int) -> float:
    back_emf, tag = m.actuator_biasprm[actuator_id, :2].tolist()
    if tag != USER_TAG:
        fallback = _previous_bias
        return fallback(m, d, actuator_id) if fallback else 0.0
    return back_emf * d.actuator_velocity[actuator_id]


def install_callbacks() -> None:
    """Install the motor's bias callback (idempotent, process-global)."""
    global _installed, _previous_bias
    with _lock:
        if _installed:
            return
        _previous_bias = mujoco.get_mjcb_act_bias()
        mujoco.set_mjcb_act_bias(_bias)
        _installed = True


def uninstall_callbacks() -> None:
    """Restore whatever bias callback was installed before ours."""
    global _installed
    with _lock:
        if not _installed:
            return
        mujoco.set_mjcb_act_bias(_previous_bias)
        _installed = False


@contextlib.contextmanager
def callbacks_suspended() -> Iterator[None]:
    """Remove our callback for the duration (model compilation), then restore it."""
    was_installed = _installed
    uninstall_callbacks()
    try:
        yield
    finally:
        if was_installed:
            install_callbacks()


def configure(spec: mujoco.MjSpec, p: BallBeamParams, motor: str, name: str = "gear_motor") -> None:
    """Make the spec's motor actuator ``motor`` ("callback" or "native") with ``p``'s constants."""
    if motor not in MOTORS:
        raise ValueError(f"motor must be one of {', '.join(MOTORS)}, got {motor!r}")
    act = spec.actuator(name)
    if motor == "native":
        # K (V - K omega) / R with K = ke, R = RM ke / (eta eta_m km): exactly kv V - kb omega.
        act.set_to_dcmotor(motorconst=[p.ke, p.ke], resistance=p.ke / p.kv, nominal=[0.0, 0.0, 0.0])
        return
    # eta_km / RM and -eta_km ke / RM, rounded as the law has always been evaluated
    eta_km = p.efficiency * p.km
    act.dyntype = mujoco.mjtDyn.mjDYN_NONE
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.biastype = mujoco.mjtBias.mjBIAS_USER
    gainprm, biasprm = np.zeros(10), np.zeros(10)
    gainprm[0] = eta_km / p.winding_resistance
    biasprm[:2] = [-eta_km * p.ke / p.winding_resistance, USER_TAG]
    act.gainprm = gainprm
    act.biasprm = biasprm


def torque(p: BallBeamParams, voltage: float, speed: float) -> float:
    """Closed-form motor torque at the gear, N m, for voltage V (V) and gear speed (rad/s).

    The motor's alone: the load's damping ``p.load_damping`` and friction act beside it.
    """
    return p.kv * voltage - p.kb * speed
