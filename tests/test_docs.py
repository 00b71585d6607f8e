"""The documentation: the API reference lists every public symbol; the docs build offline."""

from __future__ import annotations

import functools
import importlib
import importlib.util
import re
from pathlib import Path

import pytest

from tests.test_docstrings import MODULES, SKIP_WITHOUT_TORCH, TORCH_MISSING, TORCH_MODULES

ROOT = Path(__file__).resolve().parents[1]


@functools.cache
def _documented() -> frozenset[int]:
    """Objects listed in docs/api.rst's autosummary tables (without torch, not its modules')."""
    text = (ROOT / "docs" / "api.rst").read_text()
    found: set[int] = set()
    current = None
    for line in text.splitlines():
        module = re.match(r"\.\. currentmodule:: (\S+)", line)
        if module:
            name = module.group(1)
            skip = TORCH_MISSING and name in TORCH_MODULES
            current = None if skip else importlib.import_module(name)
            continue
        entry = re.match(r"   ~?([A-Za-z_][\w.]*)$", line)
        if entry and current is not None:
            obj = current
            for part in entry.group(1).split("."):
                obj = getattr(obj, part)
            found.add(id(obj))
    return frozenset(found)


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(name, marks=[pytest.mark.torch, SKIP_WITHOUT_TORCH])
        if name in TORCH_MODULES
        else name
        for name in MODULES
    ],
)
def test_every_public_symbol_is_in_the_api_reference(name: str) -> None:
    documented = _documented()
    module = importlib.import_module(name)
    missing = [
        f"{name}.{symbol}"
        for symbol in module.__all__
        if not symbol.startswith("__") and id(getattr(module, symbol)) not in documented
    ]
    assert not missing, f"add to docs/api.rst (python docs/make_api.py): {missing}"


def _conf():
    """docs/conf.py, loaded as a module."""
    spec = importlib.util.spec_from_file_location("docs_conf", ROOT / "docs" / "conf.py")
    assert spec is not None
    assert spec.loader is not None
    conf = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(conf)
    return conf


def test_the_api_reference_documents_the_torch_modules_without_torch() -> None:
    """The docs build mocks torch when it is missing, so the torch modules' pages still build."""
    conf = _conf()
    text = (ROOT / "docs" / "api.rst").read_text()
    for name in TORCH_MODULES:
        assert f".. currentmodule:: {name}" in text
    assert conf.autodoc_mock_imports == (["torch"] if TORCH_MISSING else [])


def test_intersphinx_uses_only_inventories_in_the_repository() -> None:
    conf = _conf()
    assert set(conf.intersphinx_mapping) == {"numpy", "scipy", "torch"}
    for _, inventory in conf.intersphinx_mapping.values():
        path = Path(inventory)
        assert path.is_file()
        assert path.is_relative_to(ROOT / "docs" / "_inventories")
