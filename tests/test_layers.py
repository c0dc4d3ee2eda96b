"""The layers, enforced: every import of every module walked (AST), upward ones refused.

Bottom up (docs/architecture.md): ``lvstab`` (errors, strict schemas, atomic storage)
<- ``fem`` (the finite element core) <- ``fem.flight`` (the vehicle physics) <-
``workflows``; and ``uq`` <- ``surrogates`` <- ``workflows``. ``uq`` and ``surrogates``
import nothing of ``fem`` or ``workflows``; ``lvstab`` imports none of the others.
Imports inside functions count too: a lazy upward import is still upward.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PACKAGES = ("lvstab", "fem", "uq", "surrogates", "workflows")
ALLOWED = {  # layer -> the layers it may import (itself always)
    "lvstab": set(),
    "fem": {"lvstab"},
    "fem.flight": {"lvstab", "fem"},
    "uq": {"lvstab"},
    "surrogates": {"lvstab", "uq"},
    "workflows": {"lvstab", "fem", "fem.flight", "uq", "surrogates"},
}


def layer(module: str) -> str | None:
    if module == "fem.flight" or module.startswith("fem.flight."):
        return "fem.flight"
    top = module.split(".")[0]
    return top if top in PACKAGES else None


def imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    out = []
    for node in ast.walk(tree):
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


@pytest.mark.parametrize(("module", "path"), list(modules()), ids=lambda v: str(v))
def test_no_upward_import(module, path):
    own = layer(module)
    bad = [f"{path.relative_to(ROOT)}:{line} imports {name}" for line, name in imports(path)
           if (target := layer(name)) is not None and target != own
           and target not in ALLOWED[own]]
    assert not bad, "; ".join(bad)


def test_the_walk_sees_every_package_and_would_catch_an_upward_import(tmp_path):
    assert {layer(m) for m, _ in modules()} == set(ALLOWED)
    sneaky = tmp_path / "x.py"
    sneaky.write_text("def f():\n    from workflows.campaign import run\n")
    assert imports(sneaky) == [(2, "workflows.campaign")]
