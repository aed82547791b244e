"""Controllers by name: a built-in or a user's ``module:Class``, one resolver for every command.

A spec string names a controller:

* a built-in name (:data:`~bbmujoco.analysis.catalog.BUILT_IN`), designed on a plant's model
  by :func:`~bbmujoco.analysis.catalog.build` and run on the chosen estimator;
* ``module:Class`` or ``path/to/file.py:Class``, a user's :class:`~controllers.Controller`
  subclass (it designs itself; the estimator does not apply). A module is imported with the
  working folder first on ``sys.path``, as uvicorn does; a file (a spec whose module part
  ends in ``.py``) is loaded from its path, relative to the working folder.

The constructor convention: the class is called with the keyword arguments its
``__init__`` accepts of ``params`` (the machine's
:class:`~bbmujoco.machine.params.BallBeamParams`) and ``period`` (the control period, s),
as ``inspect.signature`` shows them (a ``**kwargs`` accepts both); with none if it accepts
neither. So one file can be graded on two rigs.

:func:`resolve` checks a spec once, before anything runs, and returns a
:class:`ControllerSpec` whose :meth:`~ControllerSpec.build` makes the controller (in a worker
process too: it pickles). ``simulate``, ``montecarlo``, the env's
:meth:`~bbmujoco.envs.ControllerPolicy.from_spec` and the study, which run the controller in
this process anyway, name controllers so: a user's class is imported and constructed once
here to prove it works. ``score``, which does not trust a submission, names them by
:func:`locate` instead, which runs none of the user's code (the board loads a submission in
a process of its own, :mod:`bbmujoco.analysis.benchmark.scoring`); what the user's code
raises, at import or in its constructor, is a :class:`SubmissionFailed`.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from bbmujoco.analysis.catalog import BUILT_IN, build, check
from bbmujoco.errors import UserError
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.plant import Plant
from bbmujoco.simulation.sensors import CONTROL_PERIOD
from controllers import Controller

__all__ = ["ControllerSpec", "SubmissionFailed", "locate", "resolve"]


class SubmissionFailed(UserError):
    """The user's code raised: when its module was imported, or in its constructor."""


@dataclass(frozen=True)
class ControllerSpec:
    """A controller named and checked (made by :func:`resolve`).

    Attributes
    ----------
    name : str
        As given: a built-in name or ``module:Class``.
    estimator : str or None
        A built-in's estimator (``"true"`` or ``"kalman"``); None for a user's class.
    """

    name: str
    estimator: str | None

    @property
    def user_class(self) -> bool:
        """Whether the spec names a user's class (``module:Class``), not a built-in."""
        return ":" in self.name

    @property
    def label(self) -> str:
        """The name, with a built-in's estimator in brackets: ``lqg (kalman)``."""
        return self.name if self.user_class else f"{self.name} ({self.estimator})"

    def build(self, plant: Plant | None) -> Controller:
        """A new controller: a built-in designed on ``plant``'s model, or the user's class.

        ``plant`` is linearized, not run; a user's class designs itself and is given
        ``plant``'s parameters (the report's for None), by the constructor convention (see
        the module).

        Raises
        ------
        UserError
            If the user's constructor raises.
        """
        if self.user_class:
            return self.construct(plant.params if plant is not None else None)
        return build(self.name, plant, self.estimator)

    def construct(self, params: BallBeamParams | None) -> Controller:
        """A new instance of the user's class for machine ``params`` (default the report's).

        Its module is loaded (once per process) and the class called by the constructor
        convention (see the module).

        Raises
        ------
        SubmissionFailed
            If the module raises when it is imported, or the constructor raises.
        UserError
            If the module or the class is not there, or is not a
            :class:`~controllers.Controller` class.
        """
        cls = _user_class(self.name)
        try:
            return cls(**_arguments(cls, params or BallBeamParams()))
        except Exception as exc:  # noqa: BLE001 - the user's code: any failure is theirs
            raise SubmissionFailed(
                f"controller {self.name!r}: {cls.__name__}() raised {type(exc).__name__}: {exc}"
            ) from None


def resolve(
    spec: str, estimator: str | None = None, params: BallBeamParams | None = None
) -> ControllerSpec:
    """Check the controller ``spec`` names and the estimator it runs on.

    A built-in runs on ``estimator`` (``"true"`` or ``"kalman"``; its default for None); a
    ``module:Class`` or ``file.py:Class`` is loaded and constructed once here, for machine
    ``params`` (default the report's), to prove it works, and ignores ``estimator``.

    Raises
    ------
    UserError
        An unknown built-in, a module that does not import, a file that does not load, a
        missing attribute, not a :class:`~controllers.Controller` class, a constructor that
        raises (:class:`SubmissionFailed`), a bad estimator.
    """
    named = locate(spec, estimator)
    if named.user_class:
        named.construct(params)
    return named


def locate(spec: str, estimator: str | None = None) -> ControllerSpec:
    """Check the controller ``spec`` names as far as can be done without running its code.

    A built-in and its estimator as :func:`resolve` checks them; for ``module:Class`` its
    module must be found (only the top-level package is looked up, not imported), for
    ``file.py:Class`` the file must exist. Whether the module imports, has the class and
    the class constructs is left to :meth:`ControllerSpec.construct`.

    Raises
    ------
    UserError
        An unknown built-in, a bad estimator, a spec that is not ``module:Class``, a module
        that is not found, a file that does not exist.
    """
    if ":" not in spec:
        if spec not in BUILT_IN:
            raise UserError(
                f"controller must be one of {', '.join(BUILT_IN)} or module:Class, got {spec!r}"
            )
        return ControllerSpec(spec, check(spec, estimator))
    module_name, _, attribute = spec.rpartition(":")
    if not module_name or not attribute:
        raise UserError(f"controller {spec!r} must be a built-in name or module:Class")
    if module_name.endswith(".py"):
        if not Path(module_name).is_file():
            raise UserError(f"controller file {module_name!r} does not exist")
    else:
        top = module_name.partition(".")[0]
        _working_folder_first()
        if top not in sys.modules and importlib.util.find_spec(top) is None:
            raise UserError(
                f"controller {spec!r}: cannot import {module_name!r} (no module named {top!r})"
            )
    return ControllerSpec(spec, None)


def _working_folder_first() -> None:
    """Put the working folder on ``sys.path`` (first, if it is not there), as uvicorn does."""
    folder = os.getcwd()
    if folder not in sys.path:
        sys.path.insert(0, folder)


def _load(module_name: str) -> ModuleType:
    """The module a spec names: a file ``*.py`` loaded by path, or a module imported.

    A file is loaded once per process as a module named after its absolute path's hash (so
    two files of the same name do not clash); a module is imported with the working folder
    first on ``sys.path``.
    """
    if not module_name.endswith(".py"):
        _working_folder_first()
        return importlib.import_module(module_name)
    path = Path(module_name).resolve()
    if not path.is_file():
        raise UserError(f"controller file {module_name!r} does not exist")
    name = f"bbmujoco_submission_{hashlib.sha256(str(path).encode()).hexdigest()[:16]}"
    if name in sys.modules:
        return sys.modules[name]
    loader_spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[name] = module  # before it runs: its classes' __module__ must resolve
    try:
        loader_spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def _user_class(spec: str) -> type[Controller]:
    """Import ``module:Class`` (a spec :func:`locate` passed); UserError if unusable.

    SubmissionFailed if the import raises (the module's own code, or a module it imports,
    is not there).
    """
    module_name, _, attribute = spec.rpartition(":")
    try:
        module = _load(module_name)
    except UserError:
        raise
    except Exception as exc:  # noqa: BLE001 - whatever the import raised, the spec is unusable
        raise SubmissionFailed(
            f"controller {spec!r}: cannot import {module_name!r} ({type(exc).__name__}: {exc})"
        ) from None
    loaded = getattr(module, attribute, None)
    if loaded is None:
        raise UserError(f"controller {spec!r}: module {module_name!r} has no {attribute!r}")
    if not isinstance(loaded, type):
        raise UserError(f"controller {spec!r}: {attribute!r} is not a class")
    # validation of the user's input, not dispatch: the one exemption that
    # tests/test_architecture.py lists
    if not issubclass(loaded, Controller):
        raise UserError(f"controller {spec!r}: {attribute} is not a controllers.Controller")
    return loaded


def _arguments(cls: type, params: BallBeamParams) -> dict[str, object]:
    """The keyword arguments of the constructor convention that ``cls`` accepts."""
    offered = {"params": params, "period": CONTROL_PERIOD}
    try:
        parameters = inspect.signature(cls).parameters.values()
    except (TypeError, ValueError):  # no signature to read: call it bare
        return {}
    if any(q.kind is inspect.Parameter.VAR_KEYWORD for q in parameters):
        return offered
    names = {q.name for q in parameters if q.kind is not inspect.Parameter.POSITIONAL_ONLY}
    return {k: v for k, v in offered.items() if k in names}

