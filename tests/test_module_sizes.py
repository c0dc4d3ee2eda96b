"""Small modules, checked: no module of the product (``lvstab``, ``fem``, ``uq``,
``surrogates``, ``workflows``) over :data:`MAX_LINES` lines, so that the rule cannot drift
again; a module that grows past it is split along its seams (docs/architecture.md)."""

from pathlib import Path

from tests.test_layers import ROOT, modules

MAX_LINES = 400


def lines(path: Path) -> int:
    return len(path.read_text().splitlines())


def test_no_module_of_the_product_is_over_400_lines():
    long = {str(path.relative_to(ROOT)): lines(path) for _, path in modules()
            if lines(path) > MAX_LINES}
    assert not long, f"over {MAX_LINES} lines (split along a seam): {long}"


def test_the_count_would_catch_a_long_module(tmp_path):
    path = tmp_path / "long.py"
    path.write_text("x = 1\n" * (MAX_LINES + 1))
    assert lines(path) == MAX_LINES + 1 > MAX_LINES
    assert sum(1 for _ in modules()) > 100  # the walk sees the packages' modules
