"""Every public symbol has a numpydoc docstring (numpydoc's own validator).

The modules that need torch (:data:`TORCH_MODULES`) are checked where torch
is installed (``pytest -m torch``); without it each skips with the reason.
"""

import importlib
import inspect
import sys
from importlib.util import find_spec

import pytest
from numpydoc.validate import validate

MODULES = [
    "rs3kit",
    "rs3kit.exceptions",
    "rs3kit.risk",
    "rs3kit.shape",
    "rs3kit.sampling",
    "rs3kit.search",
    "rs3kit.testing",
    "rs3kit.dynamics",
    "rs3kit.costs",
    "rs3kit.compile",
    "rs3kit.systems",
    "rs3kit.policies",
    "rs3kit.mpc",
    "rs3kit.scenarios",
    "rs3kit.estimation",
    "rs3kit.sim",
    "rs3kit.envs",
    "rs3kit.experiments",
    "rs3kit.baselines.sdpg",
    "rs3kit.plotting",
    "rs3kit.demo",
    "rs3kit.cli",
]

# The public modules that import torch (pip install torch==2.13.0).
TORCH_MODULES = {"rs3kit.baselines.sdpg"}
TORCH_MISSING = find_spec("torch") is None
SKIP_WITHOUT_TORCH = pytest.mark.skipif(
    TORCH_MISSING, reason="needs torch (pip install torch==2.13.0, the CPU build)"
)

# Missing docstring or summary, malformed summary, undocumented or unknown
# parameters, parameters without type or description, missing Returns.
ENFORCED = {"GL08", "SS01", "SS02", "SS03", "SS05", "PR01", "PR02", "PR03", "PR04", "PR07", "RT01"}


def _public_objects(module_name: str) -> list[str]:
    """The dotted paths of a module's public classes, functions and their methods."""
    paths: list[str] = []
    module = importlib.import_module(module_name)
    assert module.__doc__, f"module {module_name} has no docstring"
    for name in module.__all__:
        if name.startswith("__"):
            continue
        obj = getattr(module, name)
        if not (inspect.isclass(obj) or inspect.isfunction(obj)):
            continue  # constants
        path = f"{obj.__module__}.{obj.__qualname__}"
        if path in paths:
            continue
        paths.append(path)
        if inspect.isclass(obj):
            for attribute, value in vars(obj).items():
                public = not attribute.startswith("_") or attribute == "__call__"
                if public and (inspect.isfunction(value) or isinstance(value, property)):
                    paths.append(f"{path}.{attribute}")
    return paths


def _public_params() -> list:
    """Every public path once, those of the torch modules marked ``torch``.

    Without torch a torch module stands as one skipped entry, its name.
    """
    params: list = []
    seen: set[str] = set()
    for module_name in MODULES:
        if module_name in TORCH_MODULES and TORCH_MISSING:
            params.append(pytest.param(module_name, marks=[pytest.mark.torch, SKIP_WITHOUT_TORCH]))
            continue
        marks = [pytest.mark.torch] if module_name in TORCH_MODULES else []
        for path in _public_objects(module_name):
            if path not in seen:
                seen.add(path)
                params.append(pytest.param(path, marks=marks, id=path))
    return params


PARAMS = _public_params()
PUBLIC = [param.values[0] for param in PARAMS if not param.marks]


def test_the_public_api_is_covered() -> None:
    assert len(PUBLIC) > 60
    assert "rs3kit.risk.measures.CVaR" in PUBLIC
    assert "rs3kit.sampling.base.SamplingDistribution.step" in PUBLIC


@pytest.mark.skipif(not TORCH_MISSING, reason="checks the message shown without torch")
def test_a_torch_module_without_torch_says_how_to_install_it(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Each module skipped here without torch does need it, and says how to get it."""
    for name in TORCH_MODULES:
        # A fresh import: the doctest collection may have left a partial module.
        monkeypatch.delitem(sys.modules, name, raising=False)
        with pytest.raises(ImportError, match=r"pip install torch==2\.13\.0"):
            importlib.import_module(name)


@pytest.mark.parametrize("path", PARAMS)
def test_numpydoc(path: str) -> None:
    errors = [
        f"{code}: {message}" for code, message in validate(path)["errors"] if code in ENFORCED
    ]
    assert not errors, f"{path}: " + "; ".join(errors)


@pytest.mark.parametrize("path", PARAMS)
def test_array_arguments_state_their_shapes(path: str) -> None:
    # Every ndarray in a "name : type" line (parameters, returns, attributes)
    # says its shape.
    for line in (inspect.getdoc(_resolve(path)) or "").splitlines():
        stripped = line.strip()
        if " : " in stripped and "ndarray" in stripped.split(" : ", 1)[1]:
            assert "shape" in stripped, f"{path}: array without a shape: {stripped!r}"
        if stripped == "ndarray":
            pytest.fail(f"{path}: a returned array without a shape")


def _resolve(path: str) -> object:
    parts = path.split(".")
    for split in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:split]))
        except ModuleNotFoundError:
            continue
        for attribute in parts[split:]:
            obj = getattr(obj, attribute)
        return obj
    raise LookupError(path)
