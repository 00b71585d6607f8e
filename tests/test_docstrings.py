"""Every public symbol has a numpydoc docstring (numpydoc's own validator)."""

import importlib
import inspect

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

# Missing docstring or summary, malformed summary, undocumented or unknown
# parameters, parameters without type or description, missing Returns.
ENFORCED = {"GL08", "SS01", "SS02", "SS03", "SS05", "PR01", "PR02", "PR03", "PR04", "PR07", "RT01"}


def _public_objects() -> list[str]:
    paths: list[str] = []
    for module_name in MODULES:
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


PUBLIC = _public_objects()


def test_the_public_api_is_covered() -> None:
    assert len(PUBLIC) > 60
    assert "rs3kit.risk.measures.CVaR" in PUBLIC
    assert "rs3kit.sampling.base.SamplingDistribution.step" in PUBLIC


@pytest.mark.parametrize("path", PUBLIC)
def test_numpydoc(path: str) -> None:
    errors = [
        f"{code}: {message}" for code, message in validate(path)["errors"] if code in ENFORCED
    ]
    assert not errors, f"{path}: " + "; ".join(errors)


@pytest.mark.parametrize("path", PUBLIC)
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
