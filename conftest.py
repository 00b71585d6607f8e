"""Pytest configuration shared by the test suite and the doctests.

torch is optional. Every test and doctest that needs it carries the ``torch``
marker, set here from what the test's code says (see :func:`_needs_torch`), so
that ``pytest -m torch`` runs exactly those (the second stage of ``.ci/run``,
after the whole suite has run without torch). Without torch they skip with the
reason: test modules through ``pytest.importorskip("torch")``, doctests that
use torch by a skip marker, and the doctests of a module that cannot be
imported without torch (``rs3kit.baselines.sdpg``) by a skipped collection.

Without torch the marker is also checked: a test that skips for lack of torch
but does not carry the marker fails, since ``pytest -m torch`` would never run
it. Mark such a test ``@pytest.mark.torch``.
"""

from __future__ import annotations

import inspect
import re
import types
from collections.abc import Generator
from importlib.util import find_spec
from pathlib import Path

import pytest

# Importing the module entry point would run the command.
collect_ignore = ["rs3kit/__main__.py"]

TORCH_MISSING = find_spec("torch") is None
INSTALL = "pip install torch==2.13.0, the CPU build"
TORCH_REASON = f"needs torch ({INSTALL})"

# The words that make a test torch's: torch itself, the torch-only policy,
# the torch-only baseline.
_WORDS = re.compile(r"torch|neural|sdpg", re.IGNORECASE)
# A module that needs torch as a whole: a top-level import or importorskip.
_MODULE_LEVEL = re.compile(
    r"^(?:import torch\b|from torch\b|(?:\w+\s*=\s*)?pytest\.importorskip\(\s*[\"']torch[\"'])",
    re.MULTILINE,
)
# A script that imports torch anywhere (a tutorial with a torch part).
_IMPORTS_TORCH = re.compile(r"^\s*(?:import torch\b|from torch\b)", re.MULTILINE)
_NOT_FOUND = "No module named 'torch'"
_DEF = re.compile(r"^\s*(?:async\s+)?def\s", re.MULTILINE)


def _source(obj: object) -> str:
    try:
        return inspect.getsource(obj)  # type: ignore[arg-type]
    except (OSError, TypeError):
        return ""


def _body(function: object) -> str:
    """A function's source from its ``def`` on (its parameters' ids count, not the decorators)."""
    source = _source(function)
    start = _DEF.search(source)
    return source[start.start() :] if start else source


def _has_torch_global(namespace: dict[str, object]) -> bool:
    """Whether a module's globals hold torch or one of its submodules."""
    return any(
        isinstance(value, types.ModuleType) and value.__name__.split(".")[0] == "torch"
        for value in namespace.values()
    )


def _script_imports_torch(value: object) -> bool:
    if not isinstance(value, Path) or value.suffix != ".py" or not value.is_file():
        return False
    return _IMPORTS_TORCH.search(value.read_text()) is not None


def _needs_torch(item: pytest.Item) -> bool:
    """Whether a collected test or doctest uses torch (the ``torch`` marker's rule).

    A doctest: its examples mention torch or its module holds torch. A test:
    its module imports torch or calls ``pytest.importorskip("torch")`` at the
    top; or its name, its parameters' ids or its function's source name torch,
    ``NeuralPolicy`` or SDPG; or a parameter is a script that imports torch
    (a tutorial with a torch part).
    """
    if isinstance(item, pytest.DoctestItem):
        test = item.dtest
        if test is None:
            return False
        examples = "\n".join(example.source for example in test.examples)
        return "torch" in examples or _has_torch_global(test.globs)
    if _WORDS.search(item.name):
        return True
    if not isinstance(item, pytest.Function):
        return False
    module = item.module
    if module is not None and (
        _has_torch_global(vars(module)) or _MODULE_LEVEL.search(_source(module))
    ):
        return True
    if _WORDS.search(_body(item.function)):
        return True
    callspec = getattr(item, "callspec", None)
    return callspec is not None and any(map(_script_imports_torch, callspec.params.values()))


def pytest_itemcollected(item: pytest.Item) -> None:
    """Mark what needs torch; without torch, skip the doctests that use it."""
    if item.get_closest_marker("torch") is None and _needs_torch(item):
        item.add_marker(pytest.mark.torch)
    if TORCH_MISSING and isinstance(item, pytest.DoctestItem) and item.get_closest_marker("torch"):
        item.add_marker(pytest.mark.skip(reason=f"doctest {TORCH_REASON}"))


@pytest.hookimpl(wrapper=True)
def pytest_make_collect_report(
    collector: pytest.Collector,
) -> Generator[None, pytest.CollectReport, pytest.CollectReport]:
    """Without torch, a module of the package that imports it skips its doctests."""
    report = yield
    if (
        TORCH_MISSING
        and report.failed
        and type(collector).__name__ == "DoctestModule"
        and _NOT_FOUND in str(report.longrepr)
    ):
        reason = f"Skipped: doctests not run: importing the module {TORCH_REASON}"
        longrepr = (str(collector.path), None, reason)
        return pytest.CollectReport(report.nodeid, "skipped", longrepr, [])
    if (
        TORCH_MISSING
        and report.skipped
        and isinstance(collector, pytest.Module)
        and _NOT_FOUND in str(report.longrepr)
        and not _MODULE_LEVEL.search(collector.path.read_text())
    ):
        # A test module skipped for lack of torch: pytest -m torch must select it.
        message = (
            f"{collector.path.name} skips without torch but pytest -m torch would not select "
            "it: call pytest.importorskip('torch') at the top of the module"
        )
        return pytest.CollectReport(report.nodeid, "failed", message, [])
    return report


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(
    item: pytest.Item, call: pytest.CallInfo[None]
) -> Generator[None, pytest.TestReport, pytest.TestReport]:
    """Without torch, a test that skips for lack of it must carry the torch marker."""
    report = yield
    if (
        TORCH_MISSING
        and report.skipped
        and item.get_closest_marker("torch") is None
        and isinstance(report.longrepr, tuple)
        and _NOT_FOUND in str(report.longrepr[2])
    ):
        report.outcome = "failed"
        report.longrepr = (
            f"{item.nodeid} skips without torch but has no torch marker, so pytest -m torch "
            "(the second stage of .ci/run) would not run it: mark it @pytest.mark.torch"
        )
    return report
