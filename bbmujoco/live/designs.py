"""The controllers the live loop switches between, all designed before it starts.

:func:`make` turns a name into a controller through the commands' resolver
(:func:`~bbmujoco.analysis.controller_spec.resolve`: a built-in designed on the machine, or
the user's ``module:Class``). :class:`Designs` designs every built-in on
every estimator it may run on before the loop starts: a design takes up to two seconds of
the interpreter, which a loop paced every 10 ms cannot share (measured: a ``tvlqr`` design
on a thread beside the loop made a quarter of its periods late), so a switch is a look-up.
"""

from __future__ import annotations

from collections.abc import Callable

from bbmujoco.analysis.catalog import BUILT_IN, ESTIMATORS
from bbmujoco.analysis.controller_spec import resolve
from bbmujoco.errors import UserError
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.models import make_plant
from controllers import Controller


def check(spec: str, estimator: str | None) -> str | None:
    """Refuse a ``spec`` that names no usable controller; the estimator it runs on.

    Raises
    ------
    UserError
        An unknown built-in, a bad estimator, a ``module:Class`` that does not construct.
    """
    return resolve(spec, estimator).estimator


def make(spec: str, estimator: str | None, p: BallBeamParams) -> tuple[Controller, str | None]:
    """The controller ``spec`` names and the estimator it runs on (None: the user's class).

    A built-in is designed on the MuJoCo machine ``p``.

    Raises
    ------
    UserError
        An unknown controller, a bad estimator for it, a class that does not construct.
    """
    named = resolve(spec, estimator)
    plant = None if named.user_class else make_plant("mujoco", p)
    return named.build(plant), named.estimator


class Designs:
    """Every built-in on every estimator it runs on, designed at once; the user's on demand.

    Parameters
    ----------
    p : BallBeamParams
        The machine the built-ins are designed on.
    progress : callable, optional
        Called with each design's name before it is made.
    """

    def __init__(
        self, p: BallBeamParams, progress: Callable[[str], None] | None = None
    ) -> None:
        self.p = p
        self._built: dict[tuple[str, str], Controller] = {}
        plant = make_plant("mujoco", p)  # one for all: the designs share its model tables
        for name in BUILT_IN:
            for estimator in ESTIMATORS:
                try:
                    check(name, estimator)
                except UserError:  # a pair that does not exist (lqg on the true state)
                    continue
                if progress is not None:
                    progress(f"{name} on {estimator}")
                try:
                    self._built[name, estimator] = resolve(name, estimator).build(plant)
                except UserError:  # none for this machine (ars: no policy trained for it)
                    continue

    def get(self, spec: str, estimator: str | None) -> tuple[Controller, str | None]:
        """The controller ``spec`` on ``estimator`` (None: its default) and its estimator.

        A built-in is the one designed at the start (reset by whoever switches to it); a
        ``module:Class`` is constructed anew.

        Raises
        ------
        UserError
            A pair that does not exist, a class that does not construct.
        """
        if spec in BUILT_IN:
            estimator = check(spec, estimator)
            if (spec, estimator) not in self._built:
                raise UserError(f"{spec} has no design for this machine")
            return self._built[spec, estimator], estimator
        return make(spec, estimator, self.p)
