"""The pause of the cyclic garbage collector (:mod:`lineanalog._collector`): off inside, as it was after — on, off,
nested, after an exception, as a decorator — and the one place the package turns the collector off."""

from __future__ import annotations

import ast
import gc
from pathlib import Path

import pytest

from lineanalog._collector import paused

PACKAGE = Path(__file__).resolve().parents[1] / "lineanalog"


@pytest.fixture
def collector():
    """Leaves the collector as the test found it, whatever the test does to it."""
    was = gc.isenabled()
    yield
    (gc.enable if was else gc.disable)()


@pytest.mark.parametrize("enabled", [True, False])
def test_off_inside_and_as_it_was_after(collector, enabled):
    (gc.enable if enabled else gc.disable)()
    with paused():
        assert not gc.isenabled()
    assert gc.isenabled() is enabled


@pytest.mark.parametrize("enabled", [True, False])
def test_an_exception_leaves_it_as_it_was_and_passes_through(collector, enabled):
    (gc.enable if enabled else gc.disable)()
    with pytest.raises(KeyError, match="inside"):
        with paused():
            assert not gc.isenabled()
            raise KeyError("inside")
    assert gc.isenabled() is enabled


def test_a_pause_inside_a_pause_leaves_it_off_until_the_outer_one_ends(collector):
    gc.enable()
    with paused():
        with paused():
            assert not gc.isenabled()
        assert not gc.isenabled()  # the inner pause found it off: it leaves it off
    assert gc.isenabled()


def test_as_a_decorator_each_call_pauses_and_restores(collector):
    seen = []

    @paused()
    def work(fail=False):
        seen.append(gc.isenabled())
        if fail:
            raise ValueError("failed")
        return "done"

    gc.enable()
    assert work() == "done" and gc.isenabled()
    with pytest.raises(ValueError):
        work(fail=True)
    assert gc.isenabled()
    gc.disable()
    assert work() == "done" and not gc.isenabled()
    assert seen == [False, False, False]


def test_the_pause_is_written_once():
    """No module but :mod:`lineanalog._collector` turns the collector off or on: reading, building and the figures
    use its pause (each had its own copy)."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "_collector.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if (isinstance(node, ast.Attribute) and node.attr in ("disable", "enable")
                    and isinstance(node.value, ast.Name) and node.value.id == "gc"):
                found.append(f"{path.relative_to(PACKAGE)}:{node.lineno}")
    assert not found, f"the collector switched outside lineanalog._collector: {found}"
    users = {"io/netlist.py", "circuit/cells.py", "plotting/__init__.py"}
    for user in users:
        assert "from lineanalog._collector import paused" in (PACKAGE / user).read_text(), user
