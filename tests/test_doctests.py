"""The examples in the library's docstrings run and print what they say (numpydoc ``Examples``)."""

import doctest
import importlib
import pkgutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("lvstab", "fem", "uq", "surrogates", "workflows")


def modules_with_examples() -> list[str]:
    """Dotted names of the library's modules whose source holds a doctest prompt."""
    names = []
    for package in PACKAGES:
        for info in pkgutil.walk_packages([str(ROOT / package)], prefix=f"{package}."):
            path = ROOT / Path(*info.name.split("."))
            source = path / "__init__.py" if info.ispkg else path.with_suffix(".py")
            if source.is_file() and ">>> " in source.read_text(encoding="utf-8"):
                names.append(info.name)
    return sorted(names)


def test_the_fast_examples_are_found() -> None:
    # the FE core and uq carry examples; a walk that finds none would pass vacuously
    found = modules_with_examples()
    assert {"fem.quadrature", "fem.elements", "uq.space", "uq.estimators"} <= set(found)


@pytest.mark.parametrize("name", modules_with_examples())
def test_docstring_examples(name: str) -> None:
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0
    assert result.failed == 0
