"""The machine's uncertain parameters: their ranges, and seeded draws of whole machines.

Each uncertain parameter is drawn uniformly between its bounds, as a factor of the nominal
value or as an absolute value (one given for a reference nominal, such as the report's
gearbox efficiency, scales with another rig's nominal); the ball is hollow (J = 2/3 M R^2)
in a given share of the draws and solid (J = 2/5 M R^2) otherwise. Draw ``i`` of seed ``s``
comes from its own generator, ``default_rng([s, i])``, so it is the same machine whichever
process draws it and however many draws there are.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from bbmujoco.errors import ParameterError, UserError
from bbmujoco.machine.params import BallBeamParams

SOLID, HOLLOW = 2.0 / 5.0, 2.0 / 3.0  # J / (M R^2) of a solid and a hollow sphere


@dataclass(frozen=True)
class Bounds:
    """A uniform range of one parameter.

    Attributes
    ----------
    low, high : float
        The range, as factors of the nominal value (``relative``) or in the parameter's
        own unit.
    relative : bool
        Whether the bounds multiply the nominal value.
    centroidal : bool
        For ``beam_inertia`` only: the factors multiply the beam's inertia about its centre
        of mass, ``J - M (L/2)^2``, and the parallel-axis part stays (a -30 % change of the
        whole 0.1 kg m^2 would put it below that bound, 0.075 kg m^2).
    reference : float or None
        For absolute bounds: the nominal value they are given for. A machine whose nominal
        differs draws from the bounds times nominal / reference, at most ``ceiling`` (on
        the reference's machine the bounds as they are).
    ceiling : float
        The largest value a scaled range reaches (an efficiency's 1).
    """

    low: float
    high: float
    relative: bool = True
    centroidal: bool = False
    reference: float | None = None
    ceiling: float = math.inf

    def about(self, nominal: float) -> tuple[float, float]:
        """The range drawn from for a machine whose value is ``nominal``: factors or values."""
        if self.reference is None:
            return self.low, self.high
        share = nominal / self.reference
        return self.low * share, min(self.high * share, self.ceiling)


#: The study's uncertainty: ball mass +-50 %, torque constant and resistance +-20 %,
#: gearbox efficiency 0.4-0.8 on the report's rig (its nominal 0.60; another rig's scaled by
#: its nominal, at most 1), beam inertia +-30 % about its centre of mass.
DEFAULT_BOUNDS = {
    "ball_mass": Bounds(0.5, 1.5),
    "motor_torque_constant": Bounds(0.8, 1.2),
    "winding_resistance": Bounds(0.8, 1.2),
    "gearbox_efficiency": Bounds(
        0.4, 0.8, relative=False, reference=BallBeamParams().gearbox_efficiency, ceiling=1.0
    ),
    "beam_inertia": Bounds(0.7, 1.3, centroidal=True),
}
#: Share of draws with a hollow ball.
DEFAULT_HOLLOW_SHARE = 0.5


@dataclass(frozen=True)
class Uncertainty:
    """The uncertain parameters and their ranges.

    Attributes
    ----------
    bounds : dict of str to Bounds
        Per parameter of :class:`~bbmujoco.machine.params.BallBeamParams`.
    hollow_share : float
        Probability that a draw's ball is hollow, 0..1.
    """

    bounds: dict[str, Bounds] = dataclasses.field(default_factory=lambda: dict(DEFAULT_BOUNDS))
    hollow_share: float = DEFAULT_HOLLOW_SHARE

    def __post_init__(self) -> None:
        fields = {f.name for f in dataclasses.fields(BallBeamParams)}
        for name, b in self.bounds.items():
            if name not in fields or name == "ball_inertia":
                raise UserError(
                    f"uncertain parameter {name!r} is not a BallBeamParams number "
                    "(ball_inertia follows the ball: solid or hollow)"
                )
            if not (math.isfinite(b.low) and math.isfinite(b.high)):
                raise UserError(f"range of {name} must be finite, got [{b.low}, {b.high}]")
            if b.low <= 0:
                raise UserError(f"range of {name} must be positive, got [{b.low}, {b.high}]")
            if b.low > b.high:
                raise UserError(f"range of {name} is inverted: low {b.low} > high {b.high}")
            if b.centroidal and (name != "beam_inertia" or not b.relative):
                raise UserError(
                    f"only a relative range of beam_inertia can be centroidal, not {name}"
                )
            if b.reference is not None and (b.relative or not b.reference > 0.0):
                raise UserError(f"the reference of {name}'s range must be a positive value")
        if not 0.0 <= self.hollow_share <= 1.0:  # also refuses NaN
            raise UserError(f"hollow_share must be within [0, 1], got {self.hollow_share}")

    def check(self, nominal: BallBeamParams) -> None:
        """Refuse ranges whose ends make an impossible machine (:class:`UserError`, one line)."""
        for name, b in self.bounds.items():
            for end in b.about(getattr(nominal, name)):
                for hollow in (False, True):
                    try:
                        _machine(nominal, {name: _value(nominal, name, b, end)}, hollow)
                    except ParameterError as exc:
                        raise UserError(
                            f"range of {name} reaches {end:g}, an impossible machine: {exc}"
                        ) from None

    def draw(self, nominal: BallBeamParams, seed: int, index: int) -> BallBeamParams:
        """Machine ``index`` of the seeded sequence ``seed`` (a valid BallBeamParams)."""
        rng = np.random.default_rng([seed, index])
        changes: dict[str, float] = {}
        for name in sorted(self.bounds):  # a fixed order: the draw does not depend on dicts
            b = self.bounds[name]
            low, high = b.about(getattr(nominal, name))
            changes[name] = _value(nominal, name, b, rng.uniform(low, high))
        return _machine(nominal, changes, rng.uniform() < self.hollow_share)

    @staticmethod
    def is_hollow(p: BallBeamParams) -> bool:
        """Whether ``p``'s ball is the hollow one (J = 2/3 M R^2)."""
        return math.isclose(p.ball_inertia, HOLLOW * p.ball_mass * p.ball_radius * p.ball_radius)


def _value(nominal: BallBeamParams, name: str, b: Bounds, drawn: float) -> float:
    """The parameter's value for a draw ``drawn`` within ``b``."""
    if not b.relative:
        return drawn
    if b.centroidal:
        offset = nominal.beam_mass * (nominal.beam_length / 2.0) ** 2
        return offset + drawn * (nominal.beam_inertia - offset)
    return drawn * getattr(nominal, name)


def _machine(nominal: BallBeamParams, changes: dict[str, float], hollow: bool) -> BallBeamParams:
    """``nominal`` with ``changes`` and a solid or hollow ball of the (changed) mass."""
    mass = changes.get("ball_mass", nominal.ball_mass)
    share = HOLLOW if hollow else SOLID
    inertia = share * mass * nominal.ball_radius * nominal.ball_radius
    return dataclasses.replace(nominal, **changes, ball_inertia=inertia)
