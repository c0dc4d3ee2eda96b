"""The mutation list (scripts/mutate.py) stays current: every snippet it mutates occurs
exactly once where it says, and every mutation names tests that exist. ``make mutate``
refuses a stale list only when it runs (hours); this fails in the default suite the
moment the code moves under a snippet."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def mutations():
    spec = importlib.util.spec_from_file_location("mutate", ROOT / "scripts" / "mutate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.MUTATIONS


def test_every_snippet_occurs_once_and_every_test_file_exists():
    stale = []
    for mu in mutations():
        text = {}
        for file, old, new in mu.edits:
            text.setdefault(file, (ROOT / file).read_text())
            if text[file].count(old) != 1:
                stale.append(f"{mu.name}: {file} holds the snippet {text[file].count(old)} times")
            text[file] = text[file].replace(old, new)
        for arg in mu.tests:
            if arg.startswith("tests/") and not (ROOT / arg.split("::")[0]).is_file():
                stale.append(f"{mu.name}: no test file {arg}")
    assert not stale, "\n".join(stale)


def test_names_are_unique():
    names = [mu.name for mu in mutations()]
    assert len(names) == len(set(names))
