"""The mutation list (scripts/mutate.py) stays current: every snippet it mutates occurs
exactly once where it says, and every mutation names tests that exist. ``make mutate``
refuses a stale list only when it runs (hours); this fails in the default suite the
moment the code moves under a snippet."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def script():
    spec = importlib.util.spec_from_file_location("mutate", ROOT / "scripts" / "mutate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def mutations():
    return script().MUTATIONS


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


def test_every_keyword_selects_a_test_of_its_files():
    """A ``-k`` word that matches no test function of the mutation's test files selects
    nothing when the list runs (an error there, hours later): caught here, from the
    files' own test names (each word of a plain ``-k`` expression)."""
    import ast
    import re

    stale = []
    for mu in mutations():
        args = list(mu.tests)
        if "-k" not in args:
            continue
        expression = args[args.index("-k") + 1]
        files = [a.split("::")[0] for a in args if a.startswith("tests/")]
        names = [n.name for f in files for n in ast.walk(ast.parse((ROOT / f).read_text()))
                 if isinstance(n, ast.FunctionDef) and n.name.startswith("test_")]
        alternatives = [[w for w in re.split(r"[\s()]+", part) if w and w not in ("and", "not")]
                        for part in expression.split(" or ")]
        if not any(all(w in n for w in words) for words in alternatives for n in names):
            stale.append(f"{mu.name}: -k {expression!r} selects no test of {files}")
    assert not stale, "\n".join(stale)


def test_only_failed_tests_and_a_broken_import_count_as_a_catch(tmp_path):
    """pytest's exit 1 (a test failed) and 2 (the mutated module cannot be imported:
    collection interrupted) are catches; 0 is a survivor; 4 (a path that does not
    exist) and 5 (nothing selected) are errors of the list, not catches."""
    import pytest

    run_tests = script().run_tests
    (tmp_path / "test_passes.py").write_text("def test_a():\n    assert True\n")
    (tmp_path / "test_fails.py").write_text("def test_a():\n    assert False\n")
    (tmp_path / "test_broken.py").write_text("import no_such_module_here\n")
    assert run_tests((str(tmp_path / "test_passes.py"),), 120)[0] is True
    assert run_tests((str(tmp_path / "test_fails.py"),), 120)[0] is False
    assert run_tests((str(tmp_path / "test_broken.py"),), 120)[0] is False
    with pytest.raises(SystemExit, match="exited 4"):
        run_tests((str(tmp_path / "test_missing.py"),), 120)
    with pytest.raises(SystemExit, match="exited 5"):
        run_tests((str(tmp_path / "test_passes.py"), "-k", "nothing_matches"), 120)
