"""The controllers package says what it holds: every module's __all__, all of it exported."""

import ast
import importlib
import pkgutil
import subprocess
import sys

import pytest

import controllers

#: Modules whose names the package does not re-export: shared input checks, the lazy loader.
INTERNAL = {"controllers.validation", "controllers._lazy", "controllers.mpc_common"}
MODULES = sorted(
    m.name for m in pkgutil.walk_packages(controllers.__path__, "controllers.") if not m.ispkg
)


@pytest.mark.parametrize("name", MODULES)
def test_every_module_says_what_it_exports(name):
    module = importlib.import_module(name)
    exported = module.__all__
    assert len(set(exported)) == len(exported)
    assert all(hasattr(module, n) for n in exported)
    # every public class and function defined here is exported
    tree = ast.parse(open(module.__file__).read())
    defined = {
        node.name
        for node in tree.body
        if isinstance(node, ast.ClassDef | ast.FunctionDef) and not node.name.startswith("_")
    }
    assert defined <= set(exported)


def test_the_package_exports_every_public_module_name():
    public = set()
    for name in MODULES:
        if name not in INTERNAL:
            public |= set(importlib.import_module(name).__all__)
    assert public == set(controllers.__all__)
    assert len(set(controllers.__all__)) == len(controllers.__all__)
    for name in controllers.__all__:
        assert f"`{name}`" in controllers.__doc__, f"the package docstring does not name {name}"
        assert getattr(controllers, name) is getattr(
            importlib.import_module(_home(name)), name
        )
    estimation = controllers.estimation
    assert set(estimation.__all__) == {
        n
        for m in MODULES
        if m.startswith("controllers.estimation.")
        for n in importlib.import_module(m).__all__
    }


def _home(name: str) -> str:
    return next(m for m in MODULES if name in importlib.import_module(m).__all__)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="module 'controllers' has no attribute 'Nope'"):
        controllers.Nope  # noqa: B018
    with pytest.raises(AttributeError, match="'controllers.estimation' has no attribute"):
        controllers.estimation.Nope  # noqa: B018


def test_the_tracking_modules_load_on_first_use():
    code = (
        "import sys, controllers\n"
        "slow = ('scipy.interpolate', 'scipy.sparse', 'controllers.tvlqr', 'controllers.mpc')\n"
        "assert not [m for m in slow if m in sys.modules], [m for m in slow if m in sys.modules]\n"
        "controllers.TimeVaryingLqr, controllers.LinearMpc\n"
        "assert all(m in sys.modules for m in slow)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
