"""The layout's rules: layers point down only, no import cycles, controllers free of MuJoCo,
and no dispatch on plant or controller types outside the classes themselves."""

import ast
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("bbmujoco", "controllers")

#: Layers from the bottom; a module may import its own subpackage or any lower layer.
LAYERS = {
    "bbmujoco": 0,  # the package itself: __init__, errors, files, progress, workers
    "bbmujoco.mjcf": 0,
    "controllers": 0,
    "bbmujoco.machine": 1,
    "bbmujoco.simulation": 2,
    "bbmujoco.analysis": 3,
    "bbmujoco.rendering": 3,
    "bbmujoco.study": 4,
    "bbmujoco.envs": 4,
    "bbmujoco.live": 4,  # the live server: the loop, a renderer and a page
    "bbmujoco.examples": 5,  # examples/, installed as bbmujoco.examples: users of it all
    "bbmujoco.learning": 5,  # training on the Gymnasium env (ARS): a user of envs and analysis
    "bbmujoco.learning.policy": 2,  # the learned policy itself, which the catalog builds
    "bbmujoco.bench": 6,  # times the ARS rollout too
    "bbmujoco.cli": 7,
    "bbmujoco.__main__": 8,
}


def _modules() -> dict[str, Path]:
    found = {}
    for package in (*PACKAGES, "mjcf", "examples"):
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[0] in ("mjcf", "examples"):  # installed inside bbmujoco
                parts = ["bbmujoco", *parts]
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Project modules that ``name`` imports anywhere in its body (functions included)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            # "from package import module" names the module; "from module import name" the module
            targets = [
                f"{node.module}.{alias.name}"
                if f"{node.module}.{alias.name}" in MODULES
                else node.module
                for alias in node.names
            ]
        else:
            continue
        for target in targets:
            while target and target not in MODULES:
                target = target.rpartition(".")[0]
            if target and target != name:
                out.add(target)
    return out


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _layer(name: str) -> str:
    return max((k for k in LAYERS if name == k or name.startswith(k + ".")), key=len)


def test_every_module_belongs_to_a_layer():
    assert len(MODULES) > 40
    for name in MODULES:  # a layer is the module itself or a package above it
        assert any(name == k or name.startswith(k + ".") for k in LAYERS), name


def test_imports_point_down_only():
    wrong = []
    for name, targets in GRAPH.items():
        for target in targets:
            own, other = _layer(name), _layer(target)
            if other != own and not LAYERS[other] < LAYERS[own]:
                wrong.append(f"{name} -> {target}")
    assert wrong == []


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles of ``graph``: its strongly connected components of two or more."""
    names = sorted(graph)
    index = {n: i for i, n in enumerate(names)}
    rows = [index[a] for a in names for b in graph[a]]
    cols = [index[b] for a in names for b in graph[a]]
    matrix = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(names), len(names)))
    count, labels = connected_components(matrix, directed=True, connection="strong")
    groups = [[n for n in names if labels[index[n]] == c] for c in range(count)]
    return [g for g in groups if len(g) > 1]


def test_no_import_cycles():
    assert _cycles(GRAPH) == []


def test_a_cycle_would_be_found():
    """The check above sees a cycle through three modules, and no cycle in a chain."""
    ring = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(ring) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_controllers_import_neither_mujoco_nor_bbmujoco():
    for name, path in MODULES.items():
        if name.startswith("controllers"):
            assert not any(t.startswith("bbmujoco") for t in GRAPH[name]), name
            assert "import mujoco" not in path.read_text(), name


@pytest.mark.slow  # over 2 s: the dev loop skips it
def test_controllers_work_with_mujoco_blocked():
    code = (
        "import sys; sys.modules['mujoco'] = None\n"
        "import numpy as np, controllers\n"
        "A = np.array([[0, 1, 0, 0], [0, -9, -15, 0], [0, 0, 0, 1], [-0.2, 0, 0, 0]])\n"
        "B = np.array([0, 53, 0, 0])\n"
        "print(controllers.design_lqr(A, B, (1, 0, 4, 0), 0.1).K.round(2).tolist())\n"
        "assert 'mujoco' not in [m.split('.')[0] for m in sys.modules if sys.modules[m]]\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("[")


#: The one place that may ask a class what it is, keyed by (module, function), with why. The
#: resolver turns a user's ``module:Class`` into a controller: it must refuse a class that is
#: not a ``controllers.Controller`` with a one-line error (validation of the user's input, not
#: dispatch between the project's own types). An entry that matches nothing fails the test,
#: so a moved function takes its exemption along.
EXEMPT = {
    ("bbmujoco.analysis.controller_spec", "_user_class"): (
        "checks a user's module:Class is a Controller"
    ),
}

#: The type checks looked for: calls whose second argument names classes, and comparisons.
TYPE_CHECKS = ("isinstance", "issubclass")


def _class_names(prefix: str) -> set[str]:
    names = set()
    for name, path in MODULES.items():
        if name.startswith(prefix):
            tree = ast.parse(path.read_text())
            names |= {n.name for n in tree.body if isinstance(n, ast.ClassDef)}
    return names


def _guarded_classes() -> set[str]:
    """Names of the plant and controller classes no code may dispatch on."""
    plants = {n for n in _class_names("bbmujoco.simulation") if n.endswith("Plant")}
    controllers = _class_names("controllers") | {"ConstantVoltage"}
    assert {"MujocoPlant", "AnalyticPlant", "LinearPlant"} <= plants
    assert {"Controller", "LqgController", "StateFeedback", "FixedGainKalman"} <= controllers
    return plants | controllers


GUARDED = _guarded_classes()


def _aliases(name: str, tree: ast.Module) -> dict[str, str]:
    """What each name a module imports stands for: local name -> dotted project name.

    ``import controllers as ctl`` binds ``ctl`` to ``controllers``; ``import controllers.base``
    binds ``controllers``; ``from controllers import Controller as C`` binds ``C`` to
    ``controllers.Controller``; relative imports resolve against the module's package.
    """
    is_package = MODULES.get(name, Path()).name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.asname:
                    out[alias.asname] = alias.name
                else:
                    head = alias.name.partition(".")[0]
                    out[head] = head
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join([*parent, *([base] if base else [])])
            for alias in node.names:
                out[alias.asname or alias.name] = f"{base}.{alias.name}"
    return out


def _dotted(node: ast.expr, aliases: dict[str, str]) -> str | None:
    """The dotted name an expression spells (``ctl.base.Controller``), imports resolved."""
    if isinstance(node, ast.Name):
        return aliases.get(node.id, node.id)
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value, aliases)
        return None if head is None else f"{head}.{node.attr}"
    return None


def _names_guarded(node: ast.AST, aliases: dict[str, str]) -> bool:
    """Whether ``node`` (a class, or a tuple of classes) names a plant or controller class."""
    for sub in ast.walk(node):
        dotted = _dotted(sub, aliases) if isinstance(sub, ast.expr) else None
        if dotted is None:
            continue
        head, _, last = dotted.rpartition(".")
        # a bare name (the module's own class) or one reached through the project's packages
        if last in GUARDED and (not head or head.partition(".")[0] in PACKAGES):
            return True
    return False


def _is_type_call(node: ast.AST) -> bool:
    return (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id == "type"
        and len(node.args) == 1
    )


def _dispatches(name: str, source: str) -> list[tuple[str, int]]:
    """Type dispatch on plant or controller classes in one module: (function, line) pairs.

    Found: ``isinstance``/``issubclass`` naming such a class, ``type(x) is/== C``, a
    ``match`` case pattern ``C()``, and ``hasattr`` on a plant, controller or estimator.
    The function is the innermost one around it (``""`` at module level).
    """
    tree = ast.parse(source)
    aliases = _aliases(name, tree)
    found = []

    def visit(node: ast.AST, function: str) -> None:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            function = node.name
        hit = False
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            if node.func.id in TYPE_CHECKS and len(node.args) == 2:
                hit = _names_guarded(node.args[1], aliases)
            elif node.func.id == "hasattr" and node.args:
                subject = ast.unparse(node.args[0]).lower()
                hit = any(word in subject for word in ("plant", "controller", "estimator"))
        elif isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            hit = any(_is_type_call(s) for s in sides) and any(
                _names_guarded(s, aliases) for s in sides if not _is_type_call(s)
            )
        elif isinstance(node, ast.MatchClass):
            hit = _names_guarded(node.cls, aliases)
        if hit:
            found.append((function, node.lineno))
        for child in ast.iter_child_nodes(node):
            visit(child, function)

    visit(tree, "")
    return found


def _violations(sources: dict[str, str]) -> tuple[list[str], set[tuple[str, str]]]:
    """The type checks of ``sources`` (module name -> code) not exempt, and the exemptions used."""
    found, used = [], set()
    for name, source in sources.items():
        for function, line in _dispatches(name, source):
            if (name, function) in EXEMPT:
                used.add((name, function))
            else:
                found.append(f"{name}:{line} in {function or 'the module'}")
    return found, used


def test_no_type_dispatch_on_plants_or_controllers():
    """No type check on a plant or controller class anywhere but the listed exemptions."""
    found, used = _violations({name: path.read_text() for name, path in MODULES.items()})
    assert found == []
    assert used == set(EXEMPT), f"exemptions that match nothing: {set(EXEMPT) - used}"


PLANTED = {
    "qualified": (
        "import controllers\n\ndef f(x):\n    return isinstance(x, controllers.Controller)\n"
    ),
    "aliased class": (
        "from controllers import Controller as C\n\ndef f(x):\n    return isinstance(x, C)\n"
    ),
    "aliased module": (
        "import controllers as ctl\n\ndef f(x):\n"
        "    return isinstance(x, (float, ctl.base.Controller))\n"
    ),
    "submodule import": (
        "import controllers.base\n\ndef f(k):\n"
        "    return issubclass(k, controllers.base.Controller)\n"
    ),
    "relative": "from .base import Controller\n\ndef f(x):\n    return isinstance(x, Controller)\n",
    "plant": (
        "from bbmujoco.simulation import mujoco_plant as mp\n\ndef f(p):\n"
        "    return type(p) is mp.MujocoPlant\n"
    ),
    "match": (
        "import controllers\n\ndef f(c):\n    match c:\n"
        "        case controllers.LqgController():\n            return 1\n"
    ),
    "hasattr": "def f(plant):\n    return hasattr(plant, 'motor')\n",
}


@pytest.mark.parametrize("kind", PLANTED)
def test_a_planted_dispatch_would_be_found(kind):
    """Each spelling of a type check on a controller or plant is found, in its function."""
    found, _ = _violations({"controllers.planted": PLANTED[kind]})
    assert len(found) == 1 and found[0].startswith("controllers.planted:") and found[0].endswith(
        " in f"
    )


def test_an_exemption_covers_its_function_only():
    """The resolver's check passes in its own function and is found in any other."""
    ((module, function),) = EXEMPT
    source = "import controllers\n\ndef {}(k):\n    return issubclass(k, controllers.Controller)\n"
    assert _violations({module: source.format(function)}) == ([], {(module, function)})
    elsewhere = _violations({module: source.format("elsewhere")})
    assert elsewhere == ([f"{module}:4 in elsewhere"], set())
    # a check on other types, or on a class of the same name outside the project, is no hit
    harmless = "import numpy as np\n\ndef f(x):\n    return isinstance(x, (float, np.ndarray))\n"
    assert _dispatches(module, harmless) == []
    assert _dispatches(module, harmless.replace("np.ndarray", "np.Controller")) == []
