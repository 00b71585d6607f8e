r"""Run configurations as TOML files: what ``rs3kit run`` did, to edit and run again.

Every ``rs3kit run`` writes ``config.toml`` beside its ``summary.json``: the
task (system, noise and its model, episode length, start, cost weights), the
episodes and seeds, the risk measure and every controller and sampling
setting. ``rs3kit run --config FILE`` reads it back and repeats the run bit
for bit; options given beside ``--config`` override the file's values.

A file may hold only some of the keys (written by hand): the others come
from the settings cell that its values pick, as ``rs3kit run`` without
``--config`` would pick it (see :func:`read_run_config`). Such a file follows
the packaged settings of the installed rs3kit; the ``config.toml`` of its run
holds every value, and repeats that run bit for bit.

Examples
--------
>>> from rs3kit.experiments import load_settings
>>> config = RunConfig(load_settings("hand").setup("pendulum", 1.0), episodes=3)
>>> read_run_config(run_config_toml(config)) == config
True
>>> partial = read_run_config('[run]\nepisodes = 3\n[task]\nsystem = "cartpole"\nnoise = 2.0')
>>> partial == RunConfig(load_settings("tuned").setup("cartpole", 2.0), episodes=3)
True
"""

from __future__ import annotations

import json
import re
import tomllib
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from rs3kit import __version__
from rs3kit._toml import toml_text
from rs3kit._validation import check_positive_int
from rs3kit.experiments.comparison import RISKS, ComparisonSetup
from rs3kit.experiments.settings import DEFAULT_SETTINGS
from rs3kit.mpc import RS3Config
from rs3kit.search import ConstantSchedule, PowerSchedule, StepSchedule

__all__ = [
    "RunConfig",
    "load_run_config",
    "read_run_config",
    "run_config_toml",
    "with_overrides",
]


@dataclass(frozen=True)
class RunConfig:
    """One ``rs3kit run``: a setting, its episodes and seeds, the risk measure.

    Parameters
    ----------
    setup : ComparisonSetup
        The task and the controller, every setting written down.
    episodes : int, default 10
        Episodes; episode ``e`` uses seed ``seed + e``.
    seed : int, default 1000
        The first episode seed (the evaluation seeds; tuning used 5000 and up).
    risk : {"cvar", "mean", "worst"}, default "cvar"
        The controller's risk measure (``"mean"`` is MPPI): CVaR at
        ``setup.gamma``, the expectation or the worst case of the scenario
        costs.
    settings : str, default "tuned"
        Where the controller's values came from (a packaged settings name or
        a file); kept as a record, the values themselves are in ``setup``.

    Raises
    ------
    ValueError
        If ``episodes`` is not positive, ``seed`` is negative or ``risk`` is
        unknown.
    """

    setup: ComparisonSetup
    episodes: int = 10
    seed: int = 1000
    risk: str = "cvar"
    settings: str = "tuned"

    def __post_init__(self) -> None:
        """Validate the run's own values (the setup validates itself)."""
        if not isinstance(self.setup, ComparisonSetup):
            message = f"setup must be a ComparisonSetup, got {type(self.setup).__name__}"
            raise TypeError(message)
        check_positive_int(self.episodes, "episodes")
        check_positive_int(self.seed, "seed", minimum=0)
        if not isinstance(self.settings, str):
            message = f"settings must be a string (a name or a path), got {self.settings!r}"
            raise TypeError(message)
        if self.risk not in RISKS:
            message = f"risk must be one of {tuple(RISKS)}, got {self.risk!r}"
            raise ValueError(message)


def _schedule_table(schedule: StepSchedule) -> dict[str, object]:
    if isinstance(schedule, ConstantSchedule):
        return {"schedule": "constant", "step_size": float(schedule.step_size)}
    if isinstance(schedule, PowerSchedule):
        return {
            "schedule": "power",
            "scale": float(schedule.scale),
            "offset": float(schedule.offset),
            "power": float(schedule.power),
        }
    message = (
        f"a run configuration holds a ConstantSchedule or a PowerSchedule, "
        f"got {type(schedule).__name__}"
    )
    raise TypeError(message)


def _schedule(table: dict[str, Any], origin: str) -> StepSchedule:
    table = dict(table)
    kind = table.pop("schedule", None)
    try:
        if kind == "constant":
            return ConstantSchedule(**table)
        if kind == "power":
            return PowerSchedule(**table)
    except TypeError as error:
        message = f"{origin}: [controller.step_size]: {error}"
        raise ValueError(message) from error
    message = f"{origin}: [controller.step_size] schedule must be 'constant' or 'power'"
    message += f", got {kind!r}"
    raise ValueError(message)


# The keys of each table, in the order they are written.
_TASK_KEYS = ("system", "noise", "noise_model", "steps", "x0", "q", "r", "angles", "gamma")
_POLICY_KEYS = (
    "policy",
    "horizon",
    "sampling",
    "sampling_variance",
    "gain_variance",
    "sampling_beta",
    "kappa",
)
_SEARCH_KEYS = tuple(f.name for f in fields(RS3Config) if f.name != "step_size")
_OPTIONAL = ("first_iterations", "polyak_from")  # None: left out of the file


def run_config_toml(config: RunConfig) -> str:
    """The TOML text of a run configuration (what :func:`read_run_config` reads back).

    Parameters
    ----------
    config : RunConfig
        The run.

    Returns
    -------
    str
        The file's text: tables ``[run]``, ``[task]``, ``[controller]`` and
        ``[controller.step_size]``.
    """
    setup = config.setup
    controller: dict[str, object] = {key: getattr(setup, key) for key in _POLICY_KEYS}
    for key in _SEARCH_KEYS:
        value = getattr(setup.controller, key)
        if value is not None:
            controller[key] = value
    controller["step_size"] = _schedule_table(setup.controller.step_size)
    task = {key: getattr(setup, key) for key in _TASK_KEYS}
    document = {
        "run": {
            "episodes": config.episodes,
            "seed": config.seed,
            "risk": config.risk,
            "settings": config.settings,
        },
        "task": {key: list(v) if isinstance(v, tuple) else v for key, v in task.items()},
        "controller": controller,
    }
    header = (
        f"rs3kit run configuration (rs3kit {__version__}).\n"
        "`rs3kit run --config FILE` repeats this run bit for bit; edit any value to change it.\n"
        "[run]: episode e uses seed `seed + e`; risk: cvar (RS3), mean (MPPI) or worst.\n"
        "[task]: noise is the std of the control noise; noise_model says where it enters:\n"
        "  clip(u + w) (clipped) or clip(u) + w (unclipped). gamma is the risk level.\n"
        "[controller]: horizon T, n_samples N, n_scenarios M, n_iterations K per step\n"
        "  (first_iterations in an episode's first); sampling draws the plans from a\n"
        "  truncated Gaussian inside the bounds or a Gaussian clipped to them, with\n"
        "  sampling_variance (gain_variance: the feedback gains'); kappa is the inverse\n"
        "  temperature of the exponential weights; polyak_from the averaged fraction of K.\n"
        "The docs: rs3kit.experiments.RunConfig, rs3kit.mpc.RS3Config."
    )
    return toml_text(document, header=header)


def _table(data: dict[str, Any], name: str, keys: tuple[str, ...], origin: str) -> dict[str, Any]:
    """A table of the file (empty where it has none), refused if it has keys of no meaning."""
    table = data.get(name, {})
    if not isinstance(table, dict):
        message = f"{origin}: {name} must be a [{name}] table, got {_shown(table)}"
        raise ValueError(message)
    unknown = set(table) - set(keys)
    if unknown:
        message = f"{origin}: [{name}] has unknown keys {sorted(unknown)} (known: {list(keys)})"
        raise ValueError(message)
    return table


# The keys every configuration file has held since the format began: a file
# with all of them (and the step size) is complete, read as it stands.
_RUN_KEYS = ("episodes", "seed", "risk", "settings")
_FIRST_SEARCH_KEYS = (
    "n_samples",
    "n_scenarios",
    "n_iterations",
    "steps_per_solve",
    "common_random_numbers",
    "include_mean",
    "kernel_sampling",
    "seed",
)


def _shown(value: object) -> str:
    """A value as the file writes it (``1.5``, ``"median"``, ``[1.0]``)."""
    return json.dumps(value, default=str)


def _named(error: Exception, given: list[tuple[str, str, object]], origin: str) -> ValueError:
    """The error of a value, naming the table, key and value it is about.

    ``given`` holds the ``(table, key, value)`` of the file that the failed
    step used; those its message names (as a word) are quoted; with only one
    candidate, that one.
    """
    text = str(error.args[0]) if isinstance(error, KeyError) and error.args else str(error)
    hits = [
        (table, key, value)
        for table, key, value in given
        if re.search(rf"(?<![\w.]){re.escape(key)}(?!\w)", text)
    ]
    if not hits and len(given) == 1:
        hits = given
    where = "; ".join(f"[{table}] {key} = {_shown(value)}" for table, key, value in hits)
    return ValueError(f"{origin}: {where}: {text}" if where else f"{origin}: {text}")


def read_run_config(text: str, *, origin: str = "the run configuration") -> RunConfig:
    """Parse the TOML text of a run configuration.

    A complete file (the one :func:`run_config_toml` writes) is read as it
    stands: ``first_iterations`` or ``polyak_from`` left out mean ``None``,
    and :class:`~rs3kit.mpc.RS3Config` fields newer than the file take their
    defaults (which reproduce what that run did). A partial file (any other
    key left out) starts from the settings cell its values pick, as
    ``rs3kit run`` without ``--config`` does: ``[run] settings`` (default
    ``"tuned"``), ``[task] system`` (``"pendulum"``), ``noise`` (1.0),
    ``noise_model`` (the settings') and ``[controller] policy``
    (``"open_loop"``); the file's values replace the cell's, and
    ``[run]`` keys left out take :class:`RunConfig`'s defaults.

    Parameters
    ----------
    text : str
        The text (as :func:`run_config_toml` writes it, or some of its keys).
    origin : str, optional
        Named in error messages (the file's path).

    Returns
    -------
    RunConfig
        The run, validated.

    Raises
    ------
    ValueError
        If the text is not TOML, a table or key is unknown, a value is out
        of range (the message names the table, the key and the value), or a
        partial file's settings cell cannot be found.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        message = f"{origin} is not valid TOML: {error}"
        raise ValueError(message) from error
    unknown = set(data) - {"run", "task", "controller"}
    if unknown:
        message = f"{origin}: unknown tables {sorted(unknown)} (known: run, task, controller)"
        raise ValueError(message)
    run = _table(data, "run", _RUN_KEYS, origin)
    task = _table(data, "task", _TASK_KEYS, origin)
    controller = _table(data, "controller", (*_POLICY_KEYS, *_SEARCH_KEYS, "step_size"), origin)
    step = controller.get("step_size")
    if step is not None and not isinstance(step, dict):
        message = f"{origin}: step_size must be a [controller.step_size] table, got {_shown(step)}"
        raise ValueError(message)
    required = {
        "run": _RUN_KEYS,
        "task": _TASK_KEYS,
        "controller": (*_POLICY_KEYS, *_FIRST_SEARCH_KEYS, "step_size"),
    }
    tables = {"run": run, "task": task, "controller": controller}
    complete = all(key in tables[name] for name, keys in required.items() for key in keys)
    base = None if complete else _cell(run, task, controller, origin)
    search_given = [("controller", k, v) for k, v in controller.items() if k in _SEARCH_KEYS]
    search_values = {key: value for _, key, value in search_given}
    try:
        if base is None:
            search = RS3Config(
                step_size=_schedule(step or {}, origin),
                **dict.fromkeys(_OPTIONAL) | search_values,
            )
        else:
            schedule = base.controller.step_size
            if step is not None:
                table = _schedule_table(schedule)
                if step.get("schedule", table["schedule"]) != table["schedule"]:
                    table = {}  # another kind of schedule: only the file's values
                schedule = _schedule(table | step, origin)
            search = replace(base.controller, step_size=schedule, **search_values)
    except (TypeError, ValueError) as error:
        if str(error).startswith(origin):  # the step size's own message
            raise
        raise _named(error, search_given, origin) from error
    setup_given = [("task", k, v) for k, v in task.items()]
    setup_given += [("controller", k, v) for k, v in controller.items() if k in _POLICY_KEYS]
    values = {key: tuple(v) if isinstance(v, list) else v for _, key, v in setup_given}
    try:
        if base is None:
            setup = ComparisonSetup(**values, controller=search)
        else:
            setup = replace(base, **values, controller=search)
    except (TypeError, ValueError) as error:
        raise _named(error, setup_given, origin) from error
    run_given = [("run", k, v) for k, v in run.items()]
    try:
        return RunConfig(setup, **{"settings": DEFAULT_SETTINGS} | dict(run))
    except (TypeError, ValueError) as error:
        raise _named(error, run_given, origin) from error


def _cell(
    run: dict[str, Any], task: dict[str, Any], controller: dict[str, Any], origin: str
) -> ComparisonSetup:
    """The settings cell a partial file's values pick (what fills the keys it leaves out)."""
    from rs3kit.experiments.settings import load_settings

    settings = run.get("settings", DEFAULT_SETTINGS)
    given = [("run", "settings", settings)] if "settings" in run else []
    try:
        if not isinstance(settings, str):
            message = f"settings must be a string (a name or a path), got {_shown(settings)}"
            raise TypeError(message)
        loaded = load_settings(settings)
    except (TypeError, ValueError) as error:
        raise _named(error, given, origin) from error
    picks = [("task", k, task[k]) for k in ("system", "noise", "noise_model") if k in task]
    picks += [("controller", "policy", controller["policy"])] if "policy" in controller else []
    try:
        return loaded.setup(
            task.get("system", "pendulum"),
            task.get("noise", 1.0),
            controller.get("policy", "open_loop"),
            noise_model=task.get("noise_model"),
        )
    except (KeyError, TypeError, ValueError) as error:
        raise _named(error, picks, origin) from error


def load_run_config(path: str | Path) -> RunConfig:
    """Read a run configuration file (``config.toml`` of an ``rs3kit run``).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    RunConfig
        The run.

    Raises
    ------
    ValueError
        If the file does not exist or does not hold a valid configuration
        (the message names the file, the table and the key).
    """
    path = Path(path)
    if not path.is_file():
        message = f"the run configuration {path} does not exist"
        raise ValueError(message)
    return read_run_config(path.read_text(), origin=str(path))


def with_overrides(config: RunConfig, **values: Any) -> RunConfig:
    """A run configuration with some values replaced (``None`` keeps the value).

    Parameters
    ----------
    config : RunConfig
        The run.
    **values
        ``episodes``, ``seed``, ``risk``, ``steps``, ``noise``,
        ``noise_model``, ``gamma``, ``horizon``, ``n_samples``,
        ``n_scenarios``, ``n_iterations``.

    Returns
    -------
    RunConfig
        The new run.
    """
    given = {key: value for key, value in values.items() if value is not None}
    run = {key: given.pop(key) for key in ("episodes", "seed", "risk") if key in given}
    search = {
        key: given.pop(key) for key in ("n_samples", "n_scenarios", "n_iterations") if key in given
    }
    controller = replace(config.setup.controller, **search)
    setup = replace(config.setup, controller=controller, **given)
    return replace(config, setup=setup, **run)
