"""Monte-Carlo sweeps: independent episode tasks on any executor, a resumable store.

A sweep expands settings x methods x seeds into :class:`EpisodeTask` objects.
Each task is a pure function of itself (its seed drives the plant and the
controller through :func:`rs3kit.sim.episode_streams`), so the costs are the
same whatever runs them: this process, a process pool, or a Dask cluster
(``distributed``'s ``Client.get_executor()``). Every finished task is written
at once to a :class:`ResultStore` (one small JSON file per task, atomically);
running the same sweep again skips what is stored, so an interrupted sweep
resumes. A failing task is retried a bounded number of times, then recorded
with its error; it never stops the others. A stored record that does not
parse or does not match its task (a truncated file, a foreign or
wrong-version record) is moved to ``quarantine/`` with a
:class:`~rs3kit.exceptions.StoreWarning` and its task runs again.
"""

from __future__ import annotations

import json
import math
import os
import time
import traceback
import warnings
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from rs3kit._progress import Progress
from rs3kit._validation import (
    check_no_nan,
    check_noise_model,
    check_positive_int,
    check_real,
    real_array,
)
from rs3kit.exceptions import StoreWarning
from rs3kit.experiments.comparison import make_controller, run_episode
from rs3kit.experiments.settings import DEFAULT_SETTINGS, load_settings
from rs3kit.experiments.table1 import SETTINGS
from rs3kit.risk import CVaR, Expectation
from rs3kit.sim import smoothness

__all__ = [
    "METHODS",
    "SYSTEMS",
    "EpisodeTask",
    "ResultStore",
    "SweepSummary",
    "bootstrap_interval",
    "dask_executor",
    "run_sweep",
    "run_task",
    "table1_tasks",
]

METHODS: tuple[str, ...] = ("RS3", "RS3 feedback", "MPPI")
"""The methods of the Table 1 sweep."""

SYSTEMS: tuple[str, ...] = ("pendulum", "cartpole")
"""The systems of the Table 1 sweep."""


@dataclass(frozen=True)
class EpisodeTask:
    """One episode of one method in one setting.

    Parameters
    ----------
    system : str
        ``"pendulum"`` or ``"cartpole"``.
    noise : float
        The control-noise standard deviation.
    method : str
        One of :data:`METHODS`.
    seed : int
        The episode seed.
    settings : str, default DEFAULT_SETTINGS
        The controllers: a packaged settings name (``"hand"``, ``"tuned"``)
        or the path of a settings file.
    noise_model : {"clipped", "unclipped"}, default "clipped"
        The plant's noise model.
    """

    system: str
    noise: float
    method: str
    seed: int
    settings: str = DEFAULT_SETTINGS
    noise_model: str = "clipped"

    def __post_init__(self) -> None:
        """Check the fields.

        Raises
        ------
        ValueError
            If ``system`` or ``method`` is unknown, ``noise`` is negative or
            not finite, or ``seed`` is negative.
        TypeError
            If a field has the wrong type.
        """
        if self.system not in SYSTEMS:
            message = f"system must be one of {SYSTEMS}, got {self.system!r}"
            raise ValueError(message)
        if self.method not in METHODS:
            message = f"method must be one of {METHODS}, got {self.method!r}"
            raise ValueError(message)
        object.__setattr__(self, "noise", check_real(self.noise, "noise", low=0.0))
        object.__setattr__(self, "seed", check_positive_int(self.seed, "seed", minimum=0))
        if not isinstance(self.settings, str) or not self.settings:
            message = f"settings must be a settings name or path, got {self.settings!r}"
            raise TypeError(message)
        check_noise_model(self.noise_model)

    @property
    def key(self) -> str:
        """A file-safe identifier, unique within a sweep.

        Returns
        -------
        str
            For instance ``"pendulum_1.0_RS3-feedback_1003"``; a sweep keeps
            one settings file and noise model per store (the CLI's folder
            ``OUT/table1/SETTINGS-NOISE_MODEL``).
        """
        return f"{self.system}_{self.noise}_{self.method.replace(' ', '-')}_{self.seed}"


def table1_tasks(
    episodes: int,
    *,
    seed: int = 1000,
    cells: Iterable[tuple[str, float]] = SETTINGS,
    methods: Iterable[str] = METHODS,
    settings: str = DEFAULT_SETTINGS,
    noise_model: str | None = None,
) -> list[EpisodeTask]:
    """The tasks of the Table 1 sweep: every setting, method and episode.

    Parameters
    ----------
    episodes : int
        Episodes per setting and method (seeds ``seed, ..., seed + E - 1``,
        the same for every method).
    seed : int, default 1000
        The first seed.
    cells : iterable of (str, float), optional
        ``(system, noise)`` pairs (all of Table 1 by default).
    methods : iterable of str, optional
        Some of :data:`METHODS` (all by default).
    settings : str, default DEFAULT_SETTINGS
        The controllers: a packaged name or a settings file's path.
    noise_model : {"clipped", "unclipped"}, optional
        The plant's noise model (the settings file's by default).

    Returns
    -------
    list of EpisodeTask
        In a fixed order.

    Raises
    ------
    ValueError
        If ``episodes < 1`` or ``seed < 0``, or a setting is not a known
        system with a non-negative noise.
    """
    episodes = check_positive_int(episodes, "episodes")
    seed = check_positive_int(seed, "seed", minimum=0)
    chosen = load_settings(settings).noise_model if noise_model is None else noise_model
    return [
        EpisodeTask(system, float(noise), method, seed + e, str(settings), chosen)
        for system, noise in cells
        for method in tuple(methods)
        for e in range(episodes)
    ]


_CONTROLLERS: dict[tuple[str, float, str, str, str], Any] = {}


def run_task(task: EpisodeTask) -> dict[str, Any]:
    """Run one task (in whatever process the executor chose).

    The controller of each (setting, method) is built once per process; its
    compiled kernel comes from the on-disk cache, not through pickling. The
    process runs its kernels on one thread (``RS3KIT_NUM_THREADS=1``): a
    sweep's parallelism is across tasks.

    Parameters
    ----------
    task : EpisodeTask
        The task.

    Returns
    -------
    dict
        The task's fields, its ``key``, ``cost``, ``smoothness`` (mean
        ``|u_t - u_(t-1)|`` of the planned controls), ``final_state`` and
        ``seconds``.
    """
    os.environ["RS3KIT_NUM_THREADS"] = "1"
    start = time.perf_counter()
    key = (task.system, task.noise, task.method, task.settings, task.noise_model)
    if key not in _CONTROLLERS:
        policy = "linear_feedback" if task.method == "RS3 feedback" else "open_loop"
        setup = load_settings(task.settings).setup(
            task.system, task.noise, policy, noise_model=task.noise_model
        )
        risk = Expectation() if task.method == "MPPI" else CVaR(setup.gamma)
        _CONTROLLERS[key] = (setup, make_controller(setup, risk))
    setup, controller = _CONTROLLERS[key]
    trajectory = run_episode(setup, controller, task.seed)
    return {
        **asdict(task),
        "key": task.key,
        "cost": trajectory.total_cost,
        "smoothness": smoothness(trajectory),
        "final_state": trajectory.states[-1].tolist(),
        "seconds": time.perf_counter() - start,
    }


class ResultStore:
    """Per-task results on disk: ``done/<key>.json`` and ``failed/<key>.json``.

    Each file is written atomically (a temporary file, flushed to disk, then
    a rename), so a killed sweep leaves only whole results and temporary
    files, which the store ignores. Every record carries the package version
    and the sweep's config. A record that does not parse or does not match
    its task (its fields, its key and its file name must agree; its version
    must be this rs3kit's) is not used: :meth:`done_keys` moves it to
    ``quarantine/`` with a :class:`~rs3kit.exceptions.StoreWarning`, so the
    sweep runs its task again; :meth:`results` skips it and
    :meth:`unusable` lists it.

    Parameters
    ----------
    directory : str or pathlib.Path
        The output directory (created).
    config : dict, optional
        The sweep's settings, stored with every record and in
        ``config.json``.
    """

    def __init__(self, directory: str | Path, config: dict[str, Any] | None = None) -> None:
        from rs3kit import __version__

        self.directory = Path(directory)
        (self.directory / "done").mkdir(parents=True, exist_ok=True)
        (self.directory / "failed").mkdir(parents=True, exist_ok=True)
        self.config = {} if config is None else dict(config)
        self.version = __version__
        if config is not None:
            self._write(self.directory / "config.json", {"version": __version__, **self.config})

    @staticmethod
    def _write(path: Path, data: dict[str, Any]) -> None:
        temporary = path.with_name(f".{path.name}.{os.getpid()}.{os.urandom(4).hex()}.tmp")
        try:
            with temporary.open("w") as handle:
                handle.write(json.dumps(data, indent=1))
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(temporary, path)
        finally:
            temporary.unlink(missing_ok=True)

    def _read(self, path: Path) -> tuple[dict[str, Any] | None, str | None]:
        """A record and ``None``, or ``None`` and why it cannot be used."""
        try:
            data = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            return None, f"does not parse ({type(error).__name__}: {error})"
        problem = _record_problem(data, path.stem, self.version)
        return (None, problem) if problem else (data, None)

    def _records(self) -> Iterator[tuple[Path, dict[str, Any] | None, str | None]]:
        for path in sorted((self.directory / "done").glob("*.json")):
            yield (path, *self._read(path))

    def done_keys(self) -> set[str]:
        """Return the keys of the finished tasks, quarantining unusable records.

        Returns
        -------
        set of str
            One per valid ``done/*.json``. Each unusable record is moved to
            ``quarantine/`` (with a :class:`~rs3kit.exceptions.StoreWarning`
            naming it and the reason), so its task counts as not done.
        """
        keys = set()
        for path, data, problem in self._records():
            if data is not None:
                keys.add(path.stem)
                continue
            folder = self.directory / "quarantine"
            folder.mkdir(exist_ok=True)
            target = folder / path.name
            if target.exists():
                target = folder / f"{path.stem}.{time.time_ns()}.json"
            os.replace(path, target)
            message = f"{path} {problem}: moved to {target} and its task runs again"
            warnings.warn(message, StoreWarning, stacklevel=2)
        return keys

    def record(self, key: str, result: dict[str, Any]) -> None:
        """Store a finished task (and clear an earlier failure).

        Parameters
        ----------
        key : str
            The task's key.
        result : dict
            What :func:`run_task` returned.

        Raises
        ------
        ValueError
            If the result would not be read back as a valid record (a
            missing field, a NaN cost, another task's key): the sweep records
            the task as failed instead of storing it.
        """
        data = {**result, "version": self.version, "config": self.config}
        problem = _record_problem(data, key, self.version)
        if problem is not None:
            message = f"the result of task {key} cannot be stored: it {problem}"
            raise ValueError(message)
        self._write(self.directory / "done" / f"{key}.json", data)
        (self.directory / "failed" / f"{key}.json").unlink(missing_ok=True)

    def fail(self, key: str, task: EpisodeTask, error: str, attempts: int) -> None:
        """Store a task that failed every attempt.

        Parameters
        ----------
        key : str
            The task's key.
        task : EpisodeTask
            The task.
        error : str
            The last traceback.
        attempts : int
            How many times it ran.
        """
        data = {**asdict(task), "error": error, "attempts": attempts, "version": self.version}
        self._write(self.directory / "failed" / f"{key}.json", data)

    def results(self) -> list[dict[str, Any]]:
        """Every usable stored result, sorted by key.

        Returns
        -------
        list of dict
            The valid records of ``done/`` (see :meth:`unusable` for the
            others; nothing is moved).
        """
        return [data for _, data, _ in self._records() if data is not None]

    def unusable(self) -> list[tuple[Path, str]]:
        """The records of ``done/`` that do not parse or do not match their task.

        Returns
        -------
        list of (pathlib.Path, str)
            Each file and why it is not used.
        """
        return [(path, problem) for path, data, problem in self._records() if data is None]

    def failures(self) -> list[dict[str, Any]]:
        """Every task that failed all its attempts and has no result since.

        Returns
        -------
        list of dict
            The readable records of ``failed/`` (a failure record that does
            not parse is skipped).
        """
        done = {path.stem for path, data, _ in self._records() if data is not None}
        records = []
        for path in sorted((self.directory / "failed").glob("*.json")):
            if path.stem in done:
                continue  # a kill between storing the result and clearing this
            try:
                data = json.loads(path.read_text())
            except (OSError, UnicodeDecodeError, json.JSONDecodeError):
                continue
            if isinstance(data, dict):
                records.append(data)
        return records


def _record_problem(data: object, stem: str, version: str) -> str | None:
    """Why a parsed ``done/`` record cannot be used (``None``: it can)."""
    if not isinstance(data, dict):
        return f"is not a record (a JSON {type(data).__name__})"
    fields: dict[str, type | tuple[type, ...]] = {
        "system": str,
        "noise": (int, float),
        "method": str,
        "seed": int,
        "key": str,
        "cost": (int, float),
        "final_state": list,
        "version": str,
    }
    for field, kind in fields.items():
        value = data.get(field)
        if isinstance(value, bool) or not isinstance(value, kind):
            return f"has no valid {field!r}"
    if data["version"] != version:
        return f"was written by rs3kit {data['version']}, not {version}"
    try:
        task = EpisodeTask(
            data["system"],
            data["noise"],
            data["method"],
            data["seed"],
            data.get("settings", DEFAULT_SETTINGS),
            data.get("noise_model", "clipped"),
        )
    except (TypeError, ValueError) as error:
        return f"holds no valid task ({error})"
    if not data["key"] == task.key == stem:
        return f"does not match its task (key {data['key']!r}, task {task.key!r}, file {stem!r})"
    cost = data["cost"]
    if math.isnan(cost) or cost < 0:
        return f"has an invalid cost {cost!r}"
    state = data["final_state"]
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in state):
        return "has an invalid final_state"
    return None


@dataclass(frozen=True)
class SweepSummary:
    """What a :func:`run_sweep` call did.

    Parameters
    ----------
    total : int
        Tasks in the sweep.
    skipped : int
        Already stored, not run again.
    completed : int
        Run and stored by this call.
    failed : int
        Failed every attempt (recorded in ``failed/``).
    wall_time_s : float
        Wall time of the call.
    """

    total: int
    skipped: int
    completed: int
    failed: int
    wall_time_s: float


def _process_pool(workers: int | None) -> ProcessPoolExecutor:
    # spawn, not fork: the parent may hold OpenMP threads, which fork breaks.
    return ProcessPoolExecutor(
        max_workers=workers or os.cpu_count(), mp_context=get_context("spawn")
    )


@contextmanager
def dask_executor(
    *, workers: int | None = None, scheduler: str | None = None
) -> Iterator[Executor]:
    """A Dask executor on a running scheduler or a new ``LocalCluster`` (a context manager).

    Parameters
    ----------
    workers : int, optional
        Start a ``distributed.LocalCluster`` of this many single-threaded
        worker processes.
    scheduler : str, optional
        The address of a running scheduler, ``tcp://HOST:PORT``.

    Yields
    ------
    concurrent.futures.Executor
        ``Client.get_executor()``; the client (and a cluster it started)
        closes when the block ends.

    Raises
    ------
    ImportError
        Without ``distributed`` (``pip install 'rs3kit[dask]'``).
    ValueError
        Unless exactly one of ``workers`` and ``scheduler`` is given.
    ConnectionError
        If the scheduler cannot be reached within 10 s.
    """
    if (workers is None) == (scheduler is None):
        message = "give exactly one of workers= and scheduler="
        raise ValueError(message)
    try:
        from distributed import Client, LocalCluster
    except ImportError as error:
        message = "Dask sweeps need distributed: pip install 'rs3kit[dask]'"
        raise ImportError(message) from error
    cluster = None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError, TypeError) as error:
            message = f"cannot connect to the Dask scheduler {scheduler}: {error}"
            raise ConnectionError(message) from error
    else:
        # No dashboard, and the scheduler's HTTP endpoint (which distributed
        # opens even so, on port 8787 by default) on a free port: two sweeps
        # on one machine must not collide.
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            scheduler_kwargs={"dashboard_address": ":0"},
        )
        client = Client(cluster)
    try:
        yield client.get_executor()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(
    tasks: list[EpisodeTask],
    store: ResultStore,
    *,
    executor: Executor | None = None,
    retries: int = 2,
    progress: bool = False,
    function: Callable[[EpisodeTask], dict[str, Any]] = run_task,
) -> SweepSummary:
    """Run the tasks that the store does not hold yet.

    Parameters
    ----------
    tasks : list of EpisodeTask
        The sweep.
    store : ResultStore
        Where results go (and what is already done).
    executor : concurrent.futures.Executor, optional
        Runs the tasks: a process pool, or a Dask ``Client.get_executor()``.
        By default a process pool with one worker per core (spawned), shut
        down at the end.
    retries : int, default 2
        Extra attempts for a task that raises, or whose worker process dies
        (the default pool is then restarted; Dask restarts its own workers).
    progress : bool, default False
        Show the progress on stderr with the failed count and the time left
        (a bar on a terminal, else a line every few seconds).
    function : callable, default run_task
        The task runner (tests substitute a failing one).

    Returns
    -------
    SweepSummary
        Counts and the wall time.
    """
    start = time.perf_counter()
    done = store.done_keys()
    pending = [task for task in tasks if task.key not in done]
    own = executor is None
    pool = _process_pool(None) if own else executor
    bar = Progress(len(pending), "episodes", enabled=progress)
    completed = failed = 0
    try:
        attempts: dict[str, int] = {}
        futures: dict[Future[dict[str, Any]], EpisodeTask] = {}
        for task in pending:
            futures[pool.submit(function, task)] = task
            attempts[task.key] = 1
        while futures:
            finished = next(as_completed(list(futures)))
            task = futures.pop(finished)
            try:
                result = finished.result()
            except BrokenProcessPool as error:
                if not own:
                    raise
                # A worker died (a crash, not an exception): every task in
                # flight is lost with it. Start a fresh pool and retry them.
                lost = [task, *futures.values()]
                futures.clear()
                pool.shutdown(wait=False, cancel_futures=True)
                pool = _process_pool(None)
                text = "".join(traceback.format_exception(error))
                for again in lost:
                    if attempts[again.key] <= retries:
                        attempts[again.key] += 1
                        futures[pool.submit(function, again)] = again
                    else:
                        store.fail(again.key, again, text, attempts[again.key])
                        failed += 1
                continue
            except Exception as error:
                if attempts[task.key] <= retries:
                    attempts[task.key] += 1
                    futures[pool.submit(function, task)] = task
                    continue
                text = "".join(traceback.format_exception(error))
                store.fail(task.key, task, text, attempts[task.key])
                failed += 1
            else:
                try:
                    store.record(task.key, result)
                except ValueError as error:
                    store.fail(task.key, task, str(error), attempts[task.key])
                    failed += 1
                else:
                    completed += 1
            bar.update(1, failed=failed)
    finally:
        bar.close()
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    return SweepSummary(
        total=len(tasks),
        skipped=len(tasks) - len(pending),
        completed=completed,
        failed=failed,
        wall_time_s=time.perf_counter() - start,
    )


def bootstrap_interval(
    costs: np.ndarray,
    statistic: Callable[[np.ndarray], float],
    *,
    level: float = 0.9,
    resamples: int = 2000,
    seed: int = 0,
) -> tuple[float, float]:
    """A percentile bootstrap confidence interval of a statistic of episode costs.

    Parameters
    ----------
    costs : ndarray of shape (E,) or (E, k)
        Episode costs; with ``k`` columns (``k`` methods on the same seeds)
        the rows are resampled together, a paired bootstrap.
    statistic : callable
        ``statistic(costs (E,) or (E, k)) -> float``.
    level : float, default 0.9
        The interval's coverage.
    resamples : int, default 2000
        Bootstrap resamples.
    seed : int, default 0
        Seeds the resampling (the report is reproducible).

    Returns
    -------
    low, high : float
        The interval.

    Raises
    ------
    ValueError
        If ``costs`` is empty or not 1-D or 2-D, ``level`` is not in (0, 1)
        or ``resamples < 1``.
    """
    costs = real_array(costs, "costs")
    if costs.ndim not in (1, 2) or costs.shape[0] == 0 or costs.size == 0:
        message = f"costs must be a non-empty (E,) or (E, k) array, got shape {costs.shape}"
        raise ValueError(message)
    check_no_nan(costs, "costs")
    level = check_real(level, "level", low=0.0, high=1.0, low_open=True, high_open=True)
    resamples = check_positive_int(resamples, "resamples")
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, costs.shape[0], size=(resamples, costs.shape[0]))
    values = np.array([statistic(costs[row]) for row in draws])
    tail = (1.0 - level) / 2.0
    return float(np.quantile(values, tail)), float(np.quantile(values, 1.0 - tail))
