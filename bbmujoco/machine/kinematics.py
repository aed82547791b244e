"""Four-bar kinematics: beam angle alpha and lever angle beta from the gear angle theta.

Two forms, each evaluated with numpy over arrays of theta (:data:`VECTOR`, the default) or
with ``math`` on one float (:data:`SCALAR`: the same formulas at a fraction of numpy's
per-call cost, for the analytic plant's integration step):

* :func:`exact` solves the loop (Freudenstein's equation) as the intersection of two circles:
  the beam end on radius L about the pivot and on radius A about the gear tip.
* :func:`closed_form` is the report's small-d/L approximation (``fourbar_motion.m``):
  alpha = asin(d/L sin theta), beta = asin(d/A (1 - cos theta)), with the report's rates
  alpha' = d/L cos theta and beta' = d/A sin theta.

Angles in rad. World frame: x along the level beam, z up, origin at the beam pivot; the gear
hinge at (L - d, -A). ``alpha`` is positive raising the free end, ``beta`` is the lever's
angle from the vertical, positive when the beam end is on the +x side of the gear tip.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bbmujoco.machine.params import BallBeamParams

KINEMATICS = ("closed-form", "exact")


class Ops(NamedTuple):
    """The elementary functions a formula is evaluated with: numpy's or ``math``'s."""

    asarray: Callable
    sin: Callable
    cos: Callable
    asin: Callable
    acos: Callable
    atan2: Callable
    hypot: Callable
    clip: Callable
    #: an angle wrapped to [-pi, pi]
    wrap: Callable


#: numpy: arrays of any shape.
VECTOR = Ops(
    lambda v: np.asarray(v, dtype=float),
    np.sin,
    np.cos,
    np.arcsin,
    np.arccos,
    np.arctan2,
    np.hypot,
    np.clip,
    lambda a: np.angle(np.exp(1j * a)),
)
#: ``math``: one float.
SCALAR = Ops(
    float,
    math.sin,
    math.cos,
    math.asin,
    math.acos,
    math.atan2,
    math.hypot,
    lambda v, low, high: min(max(v, low), high),
    lambda a: math.remainder(a, 2.0 * math.pi),
)


class Linkage(NamedTuple):
    """Linkage angles and their derivatives with respect to theta (arrays like theta).

    Attributes
    ----------
    alpha, beta : ndarray
        Beam and lever angles, rad.
    dalpha, dbeta : ndarray
        d alpha / d theta and d beta / d theta (dimensionless): alpha_dot = dalpha theta_dot.
    ddalpha, ddbeta : ndarray
        Second derivatives with respect to theta, 1/rad.
    dsin_alpha : ndarray
        d sin(alpha) / d theta: the gravity lever arm of the beam per metre of beam.
    """

    alpha: NDArray[np.float64]
    beta: NDArray[np.float64]
    dalpha: NDArray[np.float64]
    dbeta: NDArray[np.float64]
    ddalpha: NDArray[np.float64]
    ddbeta: NDArray[np.float64]
    dsin_alpha: NDArray[np.float64]


def closed_form(p: BallBeamParams, theta: ArrayLike, ops: Ops = VECTOR) -> Linkage:
    """Return the report's closed-form linkage angles and rates at gear angle(s) ``theta``."""
    th = ops.asarray(theta)
    d, L, A = p.gear_length, p.beam_length, p.lever_length
    s, c = ops.sin(th), ops.cos(th)
    return Linkage(
        alpha=ops.asin(d / L * s),
        beta=ops.asin(d / A * (1.0 - c)),
        dalpha=d / L * c,
        dbeta=d / A * s,
        ddalpha=-d / L * s,
        ddbeta=d / A * c,
        dsin_alpha=d / L * c,
    )


def gear_tip(p: BallBeamParams, theta: ArrayLike) -> NDArray[np.float64]:
    """Gear tip position (x, z), m, shape ``theta.shape + (2,)``."""
    th = np.asarray(theta, dtype=float)
    hx, hz = p.gear_hinge
    d = p.gear_length
    return np.stack([hx + d * np.cos(th), hz + d * np.sin(th)], axis=-1)


def exact(p: BallBeamParams, theta: ArrayLike, ops: Ops = VECTOR) -> Linkage:
    """Return the exact four-bar angles and their theta-derivatives at ``theta``.

    The beam end P = L (cos alpha, sin alpha) satisfies |P - T| = A with T the gear tip:
    T . (cos alpha, sin alpha) = (L^2 + |T|^2 - A^2) / (2 L), solved on the branch that is
    alpha = 0 at theta = 0. The derivatives follow by implicit differentiation of the loop.
    """
    th = ops.asarray(theta)
    L, A, d = p.beam_length, p.lever_length, p.gear_length
    (hx, hz), cth, sth = p.gear_hinge, ops.cos(th), ops.sin(th)
    tx, tz = hx + d * cth, hz + d * sth  # the gear tip T
    rho = ops.hypot(tx, tz)
    k = (L**2 + rho**2 - A**2) / (2.0 * L)
    alpha = ops.wrap(ops.atan2(tz, tx) + ops.acos(ops.clip(k / rho, -1.0, 1.0)))
    ca, sa = ops.cos(alpha), ops.sin(alpha)
    # Lever vector u = P - T, and the derivatives of P (per alpha) and T (per theta).
    ux, uz = L * ca - tx, L * sa - tz
    dPx, dPz = -L * sa, L * ca
    dTx, dTz = -d * sth, d * cth
    ddTx, ddTz = -d * cth, -d * sth
    num = ux * dTx + uz * dTz
    den = ux * dPx + uz * dPz
    dalpha = num / den
    # u' = P' alpha' - T'
    dux, duz = dPx * dalpha - dTx, dPz * dalpha - dTz
    dnum = dux * dTx + duz * dTz + ux * ddTx + uz * ddTz
    # P'' = -P
    dden = dux * dPx + duz * dPz - (ux * L * ca + uz * L * sa) * dalpha
    ddalpha = (dnum * den - num * dden) / den**2
    beta = ops.atan2(ux, uz)
    dbeta = (uz * dux - ux * duz) / A**2
    # u'' = P'' alpha'^2 + P' alpha'' - T''
    ddux = -L * ca * dalpha**2 + dPx * ddalpha - ddTx
    dduz = -L * sa * dalpha**2 + dPz * ddalpha - ddTz
    ddbeta = (uz * ddux - ux * dduz) / A**2
    return Linkage(
        alpha=alpha,
        beta=beta,
        dalpha=dalpha,
        dbeta=dbeta,
        ddalpha=ddalpha,
        ddbeta=ddbeta,
        dsin_alpha=ca * dalpha,
    )


def linkage(
    p: BallBeamParams, theta: ArrayLike, kinematics: str = "exact", ops: Ops = VECTOR
) -> Linkage:
    """Dispatch to :func:`exact` or :func:`closed_form` by name (see ``KINEMATICS``)."""
    if kinematics == "exact":
        return exact(p, theta, ops)
    if kinematics == "closed-form":
        return closed_form(p, theta, ops)
    raise ValueError(f"kinematics must be one of {', '.join(KINEMATICS)}, got {kinematics!r}")


def loop_gap(p: BallBeamParams, theta: ArrayLike, alpha: ArrayLike) -> NDArray[np.float64]:
    """Loop-closure error | |P - T| - A |, m, for given gear and beam angles."""
    T = gear_tip(p, theta)
    a = np.asarray(alpha, dtype=float)
    L = p.beam_length
    gap = np.hypot(L * np.cos(a) - T[..., 0], L * np.sin(a) - T[..., 1]) - p.lever_length
    return np.abs(gap)


def third_derivatives(
    p: BallBeamParams, theta: ArrayLike, kinematics: str = "exact"
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Return (alpha''', beta''', d^2 sin(alpha)/d theta^2) at ``theta``.

    Closed form: the derivatives of the report's rates. Exact: the second derivative of
    sin(alpha) is analytic; alpha''' and beta''' are centred differences of the analytic
    second derivatives (step 1e-5 rad, error about 1e-10 relative).
    """
    th = np.asarray(theta, dtype=float)
    if kinematics == "closed-form":
        d, L, A = p.gear_length, p.beam_length, p.lever_length
        return -d / L * np.cos(th), -d / A * np.sin(th), -d / L * np.sin(th)
    lk = linkage(p, th, kinematics)
    step = 1e-5
    plus, minus = linkage(p, th + step, kinematics), linkage(p, th - step, kinematics)
    dddalpha = (plus.ddalpha - minus.ddalpha) / (2 * step)
    dddbeta = (plus.ddbeta - minus.ddbeta) / (2 * step)
    ddsin = -np.sin(lk.alpha) * lk.dalpha**2 + np.cos(lk.alpha) * lk.ddalpha
    return dddalpha, dddbeta, ddsin
