"""The layers, enforced: every import of every module walked (AST), upward ones refused,
and no two modules importing each other, however indirectly.

Bottom up (docs/architecture.md): ``lvstab``'s modules (errors, strict schemas, atomic storage)
<- ``fem`` (the finite element core) <- ``fem.flight``'s rooms (definition <- ascent <-
loop <- search <- studies <- databook) <- ``workflows``; and ``uq`` <- ``surrogates`` <-
``workflows``. ``uq`` and ``surrogates``
import nothing of ``fem`` or ``workflows``; ``lvstab``'s modules import none of the
others. The package ``lvstab`` itself is the front door (``lvstab.evaluate``, exported
lazily from ``workflows``), which nothing imports.
Imports inside functions count too: a lazy upward import is still upward. So do the
module names a module hands to ``importlib.import_module`` as string literals (the
packages' lazy exports): a string import upward is still upward.
"""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PACKAGES = ("lvstab", "fem", "uq", "surrogates", "workflows")
FLIGHT = ("definition", "ascent", "loop", "search", "transient", "studies",
          "databook")  # bottom up
FLIGHT_LAYERS = {f"fem.flight.{room}" for room in FLIGHT} | {"fem.flight"}
BASE = {"lvstab", "fem", "uq", "surrogates"} | FLIGHT_LAYERS  # below every room of workflows
ALLOWED = {  # layer -> the layers it may import (itself always)
    "lvstab": set(),
    "fem": {"lvstab"},
    # ``fem.flight`` itself: the package (its lazy entry points) and the old paths' finder
    "fem.flight": {"lvstab", "fem", "fem.flight.search", "fem.flight.ascent",
                   "fem.flight.definition"},
    # fem.flight's rooms, each above the ones before it (fem/flight/__init__.py)
    **{f"fem.flight.{room}": {"lvstab", "fem", *(f"fem.flight.{r}" for r in FLIGHT[:i])}
       for i, room in enumerate(FLIGHT)},
    "uq": {"lvstab"},
    "surrogates": {"lvstab", "uq"},
    # workflows' rooms, by job (workflows/__init__.py): a study never imports a report,
    # an interface never a study, a report or the CLI
    "workflows.campaigns": BASE,
    "workflows.studies": BASE | {"workflows.campaigns"},
    "workflows.reports": BASE | {"workflows.campaigns", "workflows.studies"},
    "workflows.interfaces": BASE | {"workflows.campaigns"},
    "workflows.cli": BASE | {"workflows.campaigns", "workflows.studies", "workflows.reports",
                             "workflows.interfaces"},
    # ``workflows`` itself: the package and the old paths kept for one version
    "workflows": BASE | {"workflows.campaigns", "workflows.interfaces"},
    # ``lvstab/__init__``: exports the batch API lazily; no module imports it (one that
    # imports ``lvstab.errors`` imports that module, not the front door)
    "front door": {"workflows.campaigns"},
}
ROOMS = ("campaigns", "studies", "reports", "interfaces", "cli")


def layer(module: str) -> str | None:
    if module == "lvstab":  # the package itself: the front door (lvstab.evaluate)
        return "front door"
    if module.startswith("fem.flight."):
        room = module.split(".")[2]
        return f"fem.flight.{room}" if room in FLIGHT else "fem.flight"
    if module == "fem.flight":
        return "fem.flight"
    parts = module.split(".")
    if parts[0] == "workflows" and len(parts) > 1 and parts[1] in ROOMS:
        return f"workflows.{parts[1]}"
    return parts[0] if parts[0] in PACKAGES else None


OWN_MODULE = re.compile(r"(lvstab|fem|uq|surrogates|workflows)(\.\w+)*")


def imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    out = []
    strings = any((isinstance(n, ast.Name) and n.id == "import_module")
                  or (isinstance(n, ast.Attribute) and n.attr == "import_module")
                  for n in ast.walk(tree))
    for node in ast.walk(tree):
        if strings and isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and OWN_MODULE.fullmatch(node.value):
            out.append((node.lineno, node.value))  # a module name import_module may get
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module))
            # ``from fem import flight`` imports the subpackage
            out += [(node.lineno, f"{node.module}.{a.name}") for a in node.names
                    if node.module == "fem" and a.name == "flight"]
    return out


def modules():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            dotted = ".".join(path.relative_to(ROOT).with_suffix("").parts)
            yield dotted.removesuffix(".__init__"), path


def upward(module: str, path: Path) -> list[str]:
    """The imports of ``module`` (its source at ``path``) that its layer may not make."""
    own = layer(module)
    where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path.name
    return [f"{where}:{line} imports {name}" for line, name in imports(path)
            if (target := layer(name)) is not None and target != own
            and target not in ALLOWED[own]]


@pytest.mark.parametrize(("module", "path"), list(modules()), ids=lambda v: str(v))
def test_no_upward_import(module, path):
    bad = upward(module, path)
    assert not bad, "; ".join(bad)


def test_the_rooms_order_would_catch_a_violation(tmp_path):
    """A study that imports a report, an interface that imports the CLI or a study, and
    campaigns that import a study are each refused; the allowed directions pass."""
    cases = {("workflows.studies.x", "from workflows.reports.plots import margins"): False,
             ("workflows.interfaces.x", "import workflows.cli.options"): False,
             ("workflows.interfaces.x", "from workflows.studies import rare_events"): False,
             ("workflows.campaigns.x", "def f():\n    from workflows.studies.calibration "
              "import calibrate"): False,
             ("workflows.reports.x", "from workflows.studies.rare_events import Study"): True,
             ("workflows.cli.x", "from workflows.interfaces.umbridge_server import serve"): True,
             ("workflows.studies.x", "from workflows.campaigns.columns import onsets"): True}
    assert_refused_as_stated(cases, tmp_path)


def assert_refused_as_stated(cases: dict, tmp_path: Path) -> None:
    """Each ``(module, source)`` is allowed or refused by the layer check as stated."""
    for (module, source), allowed in cases.items():
        path = tmp_path / "x.py"
        path.write_text(source + "\n")
        assert (not upward(module, path)) == allowed, (module, source)


def test_the_flight_rooms_order_would_catch_a_violation(tmp_path):
    """The search importing a study, the loop importing the search, the definition
    importing the flight states are refused; the directions the rooms' order allows
    pass."""
    cases = {("fem.flight.search.x", "from fem.flight.studies.sweep import mach_sweep"): False,
             ("fem.flight.loop.x", "def f():\n    from fem.flight.search.solver import "
              "Solver"): False,
             ("fem.flight.definition.x", "import fem.flight.ascent.states"): False,
             ("fem.flight.search.x", "from fem.flight.loop.control import Loop"): True,
             ("fem.flight.databook.x", "from fem.flight.studies import margin_studies"): True}
    assert_refused_as_stated(cases, tmp_path)


def test_the_flight_hall_holds_only_its_package_files():
    """``fem/flight/`` itself keeps its ``__init__`` and the old paths' finder; every
    module lives in a room, and every room is in the layers' order."""
    top = sorted(p.name for p in (ROOT / "fem/flight").glob("*.py"))
    assert top == ["__init__.py", "moved.py"], top
    assert {p.name for p in (ROOT / "fem/flight").iterdir()
            if (p / "__init__.py").is_file()} == set(FLIGHT)


def test_workflows_top_holds_no_more_than_eight_files():
    """The rooms are where a newcomer looks: the top of ``workflows/`` keeps its
    ``__init__`` and the old paths only."""
    top = sorted(p.name for p in (ROOT / "workflows").glob("*.py"))
    assert len(top) <= 8, top
    assert {p.name for p in (ROOT / "workflows").iterdir()
            if (p / "__init__.py").is_file()} == set(ROOMS)


def test_the_walk_sees_every_package_and_would_catch_an_upward_import(tmp_path):
    assert {layer(m) for m, _ in modules()} == set(ALLOWED)
    sneaky = tmp_path / "x.py"
    sneaky.write_text("def f():\n    from workflows.campaigns.lifecycle import run\n")
    assert imports(sneaky) == [(2, "workflows.campaigns.lifecycle")]


def test_a_string_import_is_an_import(tmp_path):
    sneaky = tmp_path / "x.py"
    sneaky.write_text("from importlib import import_module\n"
                      "TABLE = {'run': 'workflows.campaigns.lifecycle'}\n"
                      "def f(name):\n    return import_module(TABLE[name])\n")
    assert (2, "workflows.campaigns.lifecycle") in imports(sneaky)


def graph() -> dict[str, set[str]]:
    """Each module's imports of the packages' modules (a package's ``__init__`` as the
    package), lazy ones included."""
    known = dict(modules())
    edges = {}
    for module, path in known.items():
        targets = set()
        for _, name in imports(path):
            while name and name not in known:  # ``from a.b import c``: c may be a name
                name = name.rpartition(".")[0]
            if name and name != module:
                targets.add(name)
        edges[module] = targets
    return edges


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles (Tarjan's strongly connected components of two or more)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle():
    """A package's ``__init__`` importing its own modules lazily is no cycle of theirs
    (they import the package only as the parent of their own name)."""
    edges = graph()
    for package in (m for m in edges if any(k.startswith(m + ".") for k in edges)):
        for module in edges:
            if module.startswith(package + "."):
                edges[module].discard(package)
    assert cycles(edges) == []


def test_the_cycle_check_would_catch_one():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
