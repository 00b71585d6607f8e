"""Write ``api.rst``: every public symbol once, under its public subpackage.

Run ``python docs/make_api.py`` after changing a module's ``__all__``;
``tests/test_docs.py`` fails while a public symbol is missing from the page.
Without torch the modules that need it are imported against Sphinx's
stand-in for it, as the docs build does: the page is the same either way.
"""

from __future__ import annotations

import importlib
import inspect
import re
import sys
from importlib.util import find_spec
from pathlib import Path
from types import ModuleType

# The public modules, in reading order (the top-level package re-exports).
MODULES = {
    "rs3kit.risk": "Risk measures",
    "rs3kit.shape": "Shape functions",
    "rs3kit.sampling": "Sampling distributions",
    "rs3kit.search": "The search update",
    "rs3kit.dynamics": "Models",
    "rs3kit.systems": "Built-in systems",
    "rs3kit.costs": "Costs",
    "rs3kit.compile": "The compile layer",
    "rs3kit.policies": "Policies",
    "rs3kit.scenarios": "Scenario sources",
    "rs3kit.mpc": "The controller",
    "rs3kit.feedback": "Closed-loop scenario prediction",
    "rs3kit.estimation": "Estimation",
    "rs3kit.sim": "Closed-loop simulation",
    "rs3kit.envs": "Gymnasium environments",
    "rs3kit.experiments": "The paper's experiments",
    "rs3kit.baselines.sdpg": "The SDPG baseline",
    "rs3kit.plotting": "Figures",
    "rs3kit.testing": "Contract checks",
    "rs3kit.exceptions": "Exceptions and warnings",
    "rs3kit.cli": "The command line",
    "rs3kit.demo": "The demo",
}


def _home(package: str, symbol: str) -> str:
    """The submodule that assigns a constant (autodoc reads its doc comment there)."""
    for name, module in sorted(sys.modules.items()):
        if not name.startswith(package + ".") or symbol not in vars(module):
            continue
        source = inspect.getsource(module)
        if re.search(rf"^{symbol}\b[^=]*=", source, re.MULTILINE):
            return name
    return package


def _import(name: str) -> ModuleType:
    """Import a public module; without torch, against Sphinx's stand-in for it."""
    if find_spec("torch") is not None:
        return importlib.import_module(name)
    from sphinx.ext.autodoc.mock import mock

    with mock(["torch"]):
        return importlib.import_module(name)


def entries() -> dict[str, list[str]]:
    """Each module's public names, skipping objects an earlier module lists.

    Classes and functions are listed under the public module; constants by
    the submodule that defines them, where their ``#:`` comment lives.
    """
    seen: set[int] = set()
    table: dict[str, list[str]] = {}
    for name in MODULES:
        module = _import(name)
        names = []
        for symbol in module.__all__:
            obj = getattr(module, symbol)
            if id(obj) in seen:
                continue
            seen.add(id(obj))
            routine = inspect.isclass(obj) or inspect.isroutine(obj)
            home = name if routine else _home(name, symbol)
            names.append(symbol if home == name else f"~{home[len(name) + 1 :]}.{symbol}")
        table[name] = names
    return table


def main() -> None:
    """Write docs/api.rst."""
    lines = [
        "API reference",
        "=============",
        "",
        "Every public class and function, under the subpackage that holds it.",
        "The top-level package :mod:`rs3kit` re-exports the most used ones",
        "(``from rs3kit import CVaR, RS3Controller, ...``).",
        "",
        ".. automodule:: rs3kit",
        "   :no-members:",
        "",
    ]
    for name, names in entries().items():
        title = MODULES[name]
        lines += [title, "-" * len(title), "", f".. automodule:: {name}", "   :no-members:", ""]
        lines += [
            f".. currentmodule:: {name}",
            "",
            ".. autosummary::",
            "   :toctree: generated",
            "",
        ]
        lines += [f"   {symbol}" for symbol in names]
        lines.append("")
    (Path(__file__).parent / "api.rst").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
