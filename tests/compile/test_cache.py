"""The kernel cache: private folders and files, checked kernels, safe fallbacks."""

import os
import shutil
import stat
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import rs3kit.compile.build as build
import rs3kit.compile.rollout as rollout_module
from rs3kit.compile import compile_rollout
from rs3kit.costs import QuadraticCost
from rs3kit.exceptions import CacheWarning, CompilationError, FallbackWarning
from rs3kit.systems import DoubleIntegrator

# Two small models whose kernels differ (and differ from the other tests').
MODELS = {
    "a": (DoubleIntegrator(dim=2), QuadraticCost([1.0, 2.0, 3.0, 4.0], [0.5, 0.5], np.zeros(4))),
    "b": (DoubleIntegrator(dim=2), QuadraticCost([4.0, 3.0, 2.0, 1.0], [0.1, 0.1], np.zeros(4))),
}
HORIZON = 7

try:
    build.compiler()
except CompilationError:  # pragma: no cover - every CI machine has gcc
    pytest.skip("no C compiler: the kernel cache is not used", allow_module_level=True)


def _inputs():
    rng = np.random.default_rng(0)
    return rng.normal(size=(3, 4)), None, rng.normal(size=(5, HORIZON, 2)), None


def _costs(name: str, backend: str = "c") -> np.ndarray:
    model, cost = MODELS[name]
    return compile_rollout(model, cost, HORIZON, backend=backend)(*_inputs())


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache folder (not yet created), and no warnings already spent."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("RS3KIT_CACHE_DIR", str(folder))
    monkeypatch.setattr(build, "_WARNED", set())
    monkeypatch.setattr(rollout_module, "_warned_fallback", False)
    return folder


def _kernel(folder: Path) -> Path:
    (kernel,) = folder.glob("kernel-*.so")
    return kernel


def test_a_new_cache_is_private_whatever_the_umask(cache) -> None:
    previous = os.umask(0o002)
    try:
        _costs("a")
    finally:
        os.umask(previous)
    kernel = _kernel(cache)
    record = kernel.with_suffix(".sha256")
    assert _mode(cache) == 0o700
    assert _mode(kernel) == 0o600
    assert _mode(record) == 0o600
    key, digest = record.read_text().split()
    assert kernel.name == f"kernel-{key}.so"
    assert digest == build._digest(kernel)
    assert not list(cache.glob(".*.tmp"))


@pytest.mark.parametrize("mode", [0o777, 0o770, 0o702])
def test_a_cache_others_can_write_is_refused(cache, mode) -> None:
    cache.mkdir(mode=0o700)
    cache.chmod(mode)
    with pytest.warns(CacheWarning, match="writable by its group or others"):
        costs = _costs("a")
    assert not list(cache.iterdir())  # nothing written there
    np.testing.assert_allclose(costs, _costs("a", "numpy"), rtol=1e-12)
    assert build.cache_dir() != cache


def test_a_cache_of_another_user_is_refused(cache, monkeypatch) -> None:
    cache.mkdir(mode=0o700)
    monkeypatch.setattr(os, "getuid", lambda: cache.stat().st_uid + 1)
    with pytest.warns(CacheWarning, match="belongs to another user"):
        folder = build.cache_dir()
    assert folder != cache
    assert _mode(folder) == 0o700


def test_an_unusable_cache_path_falls_back_to_a_private_folder(cache) -> None:
    cache.write_text("not a folder")
    with pytest.warns(CacheWarning, match="is not a folder"):
        costs = _costs("b")
    np.testing.assert_allclose(costs, _costs("b", "numpy"), rtol=1e-12)
    assert cache.read_text() == "not a folder"


def test_the_warning_comes_once_per_folder_and_reason(cache) -> None:
    cache.write_text("")
    with pytest.warns(CacheWarning):
        build.cache_dir()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        build.cache_dir()


def _build_in(folder: Path, name: str, monkeypatch) -> Path:
    """Build kernel ``name`` in ``folder``; the kernel file."""
    monkeypatch.setenv("RS3KIT_CACHE_DIR", str(folder))
    _costs(name)
    return _kernel(folder)


@pytest.mark.parametrize("damage", ["other model", "truncated", "garbage", "empty", "no record"])
def test_a_damaged_kernel_is_rebuilt_not_loaded(cache, tmp_path, monkeypatch, damage) -> None:
    reference = _costs("b", "numpy")
    other = _build_in(tmp_path / "a", "a", monkeypatch).read_bytes()
    built = _build_in(tmp_path / "b", "b", monkeypatch)
    content = {
        "other model": other,  # another model's kernel under b's name
        "truncated": built.read_bytes()[: built.stat().st_size // 3],
        "garbage": os.urandom(5000),
        "empty": b"",
        "no record": built.read_bytes(),  # as an older rs3kit left it
    }[damage]
    cache.mkdir(mode=0o700)
    target = cache / built.name
    target.write_bytes(content)
    if damage != "no record":
        shutil.copy(built.with_suffix(".sha256"), target.with_suffix(".sha256"))
    monkeypatch.setenv("RS3KIT_CACHE_DIR", str(cache))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        costs = _costs("b")
    # A kernel an earlier rs3kit left without a record is rebuilt silently.
    expected = [] if damage == "no record" else [CacheWarning]
    assert [warning.category for warning in caught] == expected
    assert all("is rebuilt" in str(warning.message) for warning in caught)
    np.testing.assert_allclose(costs, reference, rtol=1e-12)
    assert build._check(target, target.stem.removeprefix("kernel-")) is None


def test_a_kernel_that_never_loads_falls_back_to_numpy(cache, monkeypatch) -> None:
    def refuse(path, *args, **kwargs):
        raise OSError(f"{path}: cannot open shared object file")

    model, cost = MODELS["a"]
    monkeypatch.setattr(build.ctypes, "CDLL", refuse)
    # A fresh build that does not load: no rebuild (it cannot help), an error.
    with pytest.raises(CompilationError, match="cannot load the kernel"):
        compile_rollout(model, cost, HORIZON, backend="c")
    # A cached kernel that does not load is rebuilt once, then given up on.
    with (
        pytest.warns(CacheWarning, match="does not load"),
        pytest.warns(FallbackWarning, match="cannot load the kernel"),
    ):
        rollout = compile_rollout(model, cost, HORIZON)
    assert rollout.backend == "numpy"


def test_a_cache_inside_a_folder_others_may_write_is_refused(tmp_path, monkeypatch) -> None:
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)  # writable by all, not sticky: the cache could be swapped
    monkeypatch.setenv("RS3KIT_CACHE_DIR", str(shared / "cache"))
    monkeypatch.setattr(build, "_WARNED", set())
    with pytest.warns(CacheWarning, match="which its group or others may write"):
        folder = build.cache_dir()
    assert shared not in folder.parents
    shared.chmod(0o1777)  # sticky, as /tmp: entries only their owners may rename
    assert build.cache_dir() == shared / "cache"


_BUILD = """
import numpy as np
from rs3kit.compile import compile_rollout
from rs3kit.costs import QuadraticCost
from rs3kit.systems import DoubleIntegrator
rollout = compile_rollout(
    DoubleIntegrator(dim=3), QuadraticCost([1.5] * 6, [0.25] * 3, np.zeros(6)), 4, backend="c"
)
print(rollout(np.ones((2, 6)), None, np.ones((3, 4, 3))).sum())
"""


def test_concurrent_builds_end_with_one_good_kernel(cache) -> None:
    environment = {**os.environ, "RS3KIT_CACHE_DIR": str(cache)}
    workers = [
        subprocess.Popen(
            [sys.executable, "-c", _BUILD],
            env=environment,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(3)
    ]
    results = [worker.communicate(timeout=300) for worker in workers]
    assert [worker.returncode for worker in workers] == [0, 0, 0]
    assert len({out for out, _ in results}) == 1
    assert all("Warning" not in err for _, err in results), [err for _, err in results]
    kernel = _kernel(cache)
    assert build._check(kernel, kernel.stem.removeprefix("kernel-")) is None
    assert not list(cache.glob(".*.tmp"))
