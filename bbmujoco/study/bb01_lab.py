"""E18, the BB01 lab: Quanser's own designs and ours on the MuJoCo BB01.

Quanser's SRV02 experiment #4 (``setup_srv02_exp04_bb01.m``) designs a PV position loop for
the servo to a peak time of 0.15 s and 5 % overshoot, and a PD loop for the ball to settle
within 4 % in 3.5 s with 10 % overshoot, from the servo's first-order K and tau
(``d_model_param.m``, :func:`~bbmujoco.machine.servo.first_order`) and the ball's K_bb
(``d_bb01_model_param.m``); :mod:`controllers.cascade` holds the formulas and the law.
Here they run on the MuJoCo BB01:

* the servo alone (the linkage removed, as in the bump test) under the PV loop, a step of
  :data:`SERVO_STEP` rad of its reference: the measured peak time and overshoot;
* the whole machine under the cascade, a step of the ball's reference from mid-beam by
  :data:`BALL_STEP` of the beam: the settling time to 4 %, the overshoot, the error left;
* the tracking benchmark on the BB01 (its suite at the BB01's beam, the course's failure
  rule) for the cascade and for our LQR, tvlqr, scheduled and MPC, designed for the BB01 by
  the same code as for the report's rig.

The experiment is the BB01's: in a study of another rig it runs on the BB01 preset.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import mujoco
import numpy as np

from bbmujoco.analysis import benchmark
from bbmujoco.analysis.catalog import mid_beam
from bbmujoco.analysis.metrics import settling_time, step_metrics
from bbmujoco.analysis.operating_point import linearize
from bbmujoco.machine.params import BallBeamParams, load_params
from bbmujoco.machine.servo import first_order, servo_model
from bbmujoco.simulation.loop import simulate
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.reference import Reference
from bbmujoco.simulation.run import Run
from bbmujoco.simulation.sensors import CONTROL_PERIOD
from bbmujoco.study.definitions import Outcome, Quantity
from controllers import Controller
from controllers.cascade import (
    CascadeGains,
    QuanserCascade,
    bb_pd_design,
    peak_time_specs,
    pv_design,
    settling_specs,
)

#: The rig the lab is written for.
RIG = "bb01"
#: ``setup_srv02_exp04_bb01.m``'s specifications (VoltPAQ amplifier): the servo's peak time
#: (s) and overshoot (%); the ball's settling time (s), its band (a fraction of the step)
#: and overshoot (%).
SERVO_PEAK_TIME, SERVO_OVERSHOOT = 0.15, 5.0
BALL_SETTLING_TIME, BALL_BAND, BALL_OVERSHOOT = 3.5, 0.04, 10.0
#: Its velocity filters: the servo's cut-off (rad/s) and damping, the ball's cut-off (rad/s).
SERVO_FILTER, SERVO_FILTER_DAMPING = 2.0 * math.pi * 50.0, 0.9
BALL_FILTER = 2.0 * math.pi * 1.0
#: The servo's reference step, rad, and the ball's, a fraction of the beam from mid-beam.
SERVO_STEP = 0.5
BALL_STEP = 0.2
#: Physics steps per control period of the servo-alone run.
SERVO_SUBSTEPS = 10
#: Controllers scored beside the cascade.
OURS = ("lqr", "tvlqr", "scheduled", "mpc")
#: The cascade by name, for the benchmark (it designs itself on the BB01).
CASCADE = "bbmujoco.study.bb01_lab:LabCascade"
#: The benchmark's cases in a quick study (a full one runs the whole suite).
QUICK_CASES = ("step-0.2-0.8", "square")


def k_bb(p: BallBeamParams) -> float:
    """The courseware's ball gain (``d_bb01_model_param.m``), m/s^2/rad.

    ``m_b g r_arm r_b^2 / (L (m_b r_b^2 + J_b))``: the ball's acceleration per servo angle
    of a level beam hinged at one end and lifted by the arm at the other.
    """
    m, r = p.ball_mass, p.ball_radius
    return m * p.g * p.gear_length * r**2 / (p.beam_length * (m * r**2 + p.ball_inertia))


def lab_gains(p: BallBeamParams, model: str = "mujoco") -> CascadeGains:
    """The courseware's cascade designed for ``p``, trimmed on ``model`` at mid-beam.

    The one addition to the courseware's law is the trim: the voltage and servo angle that
    hold our beam level at mid-beam (Quanser's servo model carries no load; ours holds the
    beam's weight through the linkage).
    """
    gain, tau = first_order(p)
    kp, kv = pv_design(gain, tau, *peak_time_specs(SERVO_OVERSHOOT, SERVO_PEAK_TIME))
    omega_n, zeta = settling_specs(BALL_OVERSHOOT, BALL_SETTLING_TIME, BALL_BAND)
    kc, z = bb_pd_design(k_bb(p), omega_n, zeta)
    lin = linearize(make_plant(model, p), mid_beam(p))
    return CascadeGains(
        kp=kp,
        kv=kv,
        kc=kc,
        z=z,
        ball_sign=float(np.sign(lin.A[3, 0])),
        wcf=SERVO_FILTER,
        zetaf=SERVO_FILTER_DAMPING,
        wf=BALL_FILTER,
        theta_limit=p.servo_range,
        u0=lin.u0,
        theta0=float(lin.x0[0]),
    )


@functools.cache
def _bb01_gains() -> CascadeGains:
    return lab_gains(load_params(rig=RIG))


class LabCascade(QuanserCascade):
    """The courseware's cascade for the BB01 preset, built with no arguments (a user's class).

    The benchmark constructs a user's class by name; this one designs itself on the preset
    (once per process).
    """

    def __init__(self) -> None:
        super().__init__(_bb01_gains(), CONTROL_PERIOD)


def servo_step(p: BallBeamParams, gains: CascadeGains, duration: float) -> Run:
    """The PV loop on the MuJoCo servo alone: a :data:`SERVO_STEP` rad step of its reference.

    The gear angle is read through the rig's encoder each control period, the voltage held
    over the period and limited to the rated voltage; no trim (the servo carries no load).
    The angle is ``x[:, 0]``, its reference ``extra["theta_ref"]``.
    """
    model = servo_model(p, "callback", CONTROL_PERIOD / SERVO_SUBSTEPS)
    data = mujoco.MjData(model)
    quantum = 2.0 * math.pi / p.encoder_counts
    pv = QuanserCascade(replace(gains, u0=0.0), CONTROL_PERIOD)
    pv.reset([0.0, 0.0, 0.0, 0.0])
    n = round(duration / CONTROL_PERIOD)
    x, u = np.zeros((n + 1, 4)), np.zeros(n + 1)
    for k in range(n + 1):
        x[k, 0], x[k, 1] = data.qpos[0], data.qvel[0]
        reading = quantum * round(float(data.qpos[0]) / quantum)
        voltage = pv.servo_voltage(reading, SERVO_STEP)
        u[k] = min(max(voltage, -p.rated_voltage), p.rated_voltage)
        data.ctrl[0] = u[k]
        if k < n:
            for _ in range(SERVO_SUBSTEPS):
                mujoco.mj_step(model, data)
    t = np.arange(n + 1) * CONTROL_PERIOD
    return Run(t=t, x=x, u=u, t_ball_off=math.nan, extra={"theta_ref": np.full(n + 1, SERVO_STEP)})


def peak(t: np.ndarray, y: np.ndarray, target: float) -> tuple[float, float]:
    """(peak time s, overshoot % of ``target``) of a step response from 0 to ``target``."""
    k = int(np.argmax(y * np.sign(target)))
    return float(t[k]), max(0.0, 100.0 * (y[k] / target - 1.0))


def ball_step(p: BallBeamParams, model: str, controller: Controller, duration: float) -> Run:
    """``controller`` on the whole machine: the ball's reference from mid-beam by BALL_STEP L.

    With the rig's sensors, under its voltage limit, from rest at mid-beam.
    """
    r0 = mid_beam(p)
    return simulate(
        make_plant(model, p),
        controller,
        [0.0, 0.0, r0, 0.0],
        duration,
        reference=Reference.constant(r0 + BALL_STEP * p.beam_length),
        saturation=p.rated_voltage,
    )


def _ball_values(p: BallBeamParams, run: Run, prefix: str) -> dict[str, float]:
    r0 = mid_beam(p)
    r_to = r0 + BALL_STEP * p.beam_length
    s = step_metrics(run.t, run.x[:, 2], r0, r_to, 0.0, float(run.t[-1]), band=BALL_BAND)
    own = settling_time(
        run.t, run.x[:, 2], s.final_value, BALL_BAND * (r_to - r0), 0.0, float(run.t[-1])
    )
    return {
        f"{prefix}_ts": s.settling_time,
        f"{prefix}_ts_own": own,
        f"{prefix}_overshoot": s.overshoot,
        f"{prefix}_error_mm": 1e3 * (s.final_value - r_to),
    }


def bb01_lab(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    """E18: the courseware's cascade and our controllers on the BB01 machine ``p``."""
    gains = lab_gains(p, model)
    duration = 10.0 if quick else 15.0
    values = {"kp": gains.kp, "kv": gains.kv, "kc": gains.kc, "z": gains.z, "k_bb": k_bb(p)}
    runs: dict[str, Run] = {}
    cascade = ball_step(p, model, QuanserCascade(gains, CONTROL_PERIOD), duration)
    runs["cascade"] = cascade
    values.update(_ball_values(p, cascade, "ball"))
    from bbmujoco.analysis.catalog import build

    lqr = ball_step(p, model, build("lqr", make_plant(model, p)), duration)
    runs["lqr"] = lqr
    values.update(_ball_values(p, lqr, "lqr"))
    if model == "mujoco":
        servo = servo_step(p, gains, 1.0)
        runs["servo"] = servo
        values["servo_tp"], values["servo_overshoot"] = peak(servo.t, servo.x[:, 0], SERVO_STEP)
        board = benchmark.score(
            (CASCADE, *OURS),
            params=p,
            rig=RIG,
            cases=QUICK_CASES if quick else None,
            limits=benchmark.UNTIMED,  # our own cascade: its numbers free of the machine's load
            jobs=1,
        )
        for name, row in zip(SCORED, board.rows, strict=True):
            values[f"J_{name}"] = row.J
            values[f"failed_{name}"] = float(row.failures)
    return Outcome(values=values, runs=runs)


#: The controllers of the benchmark rows, as E18's table names them.
SCORED = ("LabCascade", *OURS)


def quantities() -> tuple[Quantity, ...]:
    """E18's rows: the designs, the specs measured, the benchmark's scores."""
    spec_ts = f"≤ {BALL_SETTLING_TIME:g} (spec)"
    return (
        Quantity("kp", "PV kp, V/rad (d_pv_design)", "—"),
        Quantity("kv", "PV kv, V s/rad", "—"),
        Quantity("k_bb", "K_bb, m/s²/rad (d_bb01_model_param)", "0.418"),
        Quantity("kc", "PD Kc, rad s/m (d_bb01_pd, ideal)", "—"),
        Quantity("z", "PD zero z, rad/s", "—"),
        Quantity("servo_tp", "servo peak time, s", f"{SERVO_PEAK_TIME:g} (spec)"),
        Quantity("servo_overshoot", "servo overshoot, %", f"{SERVO_OVERSHOOT:g} (spec)"),
        Quantity("ball_ts", "cascade: ball settling to 4 % of the step, s", spec_ts),
        Quantity("ball_ts_own", "cascade: settling to 4 % about its own final value, s", spec_ts),
        Quantity("ball_overshoot", "cascade: ball overshoot, %", f"≤ {BALL_OVERSHOOT:g} (spec)"),
        Quantity("ball_error_mm", "cascade: final error, mm", "—"),
        Quantity("lqr_ts", "our LQR: settling to 4 %, s", "—"),
        Quantity("lqr_overshoot", "our LQR: overshoot, %", "—"),
        Quantity("lqr_error_mm", "our LQR: final error, mm", "—"),
        *(Quantity(f"J_{name}", f"benchmark J, {name}", "—") for name in SCORED),
        *(Quantity(f"failed_{name}", f"benchmark failed cases, {name}", "—") for name in SCORED),
    )


def verdict(results: dict[str, dict[str, Outcome]]) -> list[str]:
    """The specs met or missed on MuJoCo, a line each."""
    v = results["E18"]["mujoco"].values

    def line(what: str, measured: float, spec: float, unit: str) -> str:
        met = "met" if measured <= spec else "missed"
        return f"- {what}: {measured:.3g} {unit} against {spec:g} {unit}: **{met}**"

    return [
        "Specifications on the MuJoCo BB01 (the courseware's designs as the lab makes them):",
        "",
        line("servo peak time", v["servo_tp"], SERVO_PEAK_TIME, "s"),
        line("servo overshoot", v["servo_overshoot"], SERVO_OVERSHOOT, "%"),
        line("ball settling time to 4 %", v["ball_ts"], BALL_SETTLING_TIME, "s"),
        line("ball overshoot", v["ball_overshoot"], BALL_OVERSHOOT, "%"),
        "",
    ]
