"""The documentation: the API reference lists every public symbol; the docs build offline."""

from __future__ import annotations

import importlib
import importlib.util
import re
from pathlib import Path

from tests.test_docstrings import MODULES

ROOT = Path(__file__).resolve().parents[1]


def _documented() -> set[int]:
    """Objects listed in docs/api.rst's autosummary tables."""
    text = (ROOT / "docs" / "api.rst").read_text()
    found: set[int] = set()
    current = None
    for line in text.splitlines():
        module = re.match(r"\.\. currentmodule:: (\S+)", line)
        if module:
            current = importlib.import_module(module.group(1))
            continue
        entry = re.match(r"   ~?([A-Za-z_][\w.]*)$", line)
        if entry and current is not None:
            obj = current
            for part in entry.group(1).split("."):
                obj = getattr(obj, part)
            found.add(id(obj))
    return found


def test_every_public_symbol_is_in_the_api_reference() -> None:
    documented = _documented()
    missing = []
    for name in MODULES:
        module = importlib.import_module(name)
        for symbol in module.__all__:
            if symbol.startswith("__"):
                continue
            if id(getattr(module, symbol)) not in documented:
                missing.append(f"{name}.{symbol}")
    assert not missing, f"add to docs/api.rst (python docs/make_api.py): {missing}"


def test_intersphinx_uses_only_inventories_in_the_repository() -> None:
    spec = importlib.util.spec_from_file_location("docs_conf", ROOT / "docs" / "conf.py")
    assert spec is not None
    assert spec.loader is not None
    conf = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(conf)
    assert set(conf.intersphinx_mapping) == {"numpy", "scipy", "torch"}
    for _, inventory in conf.intersphinx_mapping.values():
        path = Path(inventory)
        assert path.is_file()
        assert path.is_relative_to(ROOT / "docs" / "_inventories")
