"""Tuning the Table 1 controllers with Optuna, inside the real-time budget.

One study tunes one cell (system, noise level, policy class, plant noise
model). Each trial draws a controller with Optuna's TPE sampler (horizon,
``N``, ``M``, ``K``, the first solve's ``K``, ``kappa``, the sampling and gain
variances, the step schedule, the Polyak fraction, the plan sampling), runs
it on the tuning seeds (5000 and up, never the evaluation seeds 1000-1049)
and scores it by the CVaR(0.9) of the episode costs. Episodes are Optuna's
pruning steps: after each one the trial reports the CVaR so far, and the
median pruner stops trials that trail the median of earlier ones at the same
episode.

A controller must also fit the real-time budget: a warm step (every solve
after the first) may take at most the model's time step (50 ms for the
pendulum, 20 ms for the cart-pole) on the machine that tunes, measured on
one thread. The trial measures it first (a few warm solves from the start
state) and again over its episodes; a trial over budget is *infeasible*: it
is stopped, stored with its measured time, and the sampler learns the
constraint (``constraints_func``). The study lives in the storage (an SQLite
file): running the command again resumes it with the trials added up.

Optuna is optional: ``pip install 'rs3kit[tune]'``.
"""

from __future__ import annotations

import importlib
import os
import time
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rs3kit._validation import (
    check_no_nan,
    check_noise_model,
    check_positive_int,
    check_real,
    real_array,
)
from rs3kit.experiments.comparison import (
    PAPER_TABLE1,
    ComparisonSetup,
    make_controller,
    run_episode,
)
from rs3kit.experiments.settings import POLICIES, CellSettings, Settings, load_settings
from rs3kit.risk import CVaR
from rs3kit.sim import episode_streams
from rs3kit.systems import CartPole, Pendulum

__all__ = [
    "RULE",
    "TUNING_SEED",
    "RuleChoice",
    "TuningStudy",
    "best_cell",
    "budget_curve",
    "budget_ms",
    "cell_params",
    "cheapest_within_best",
    "export_settings",
    "measure_warm_step",
    "suggest_cell",
    "tune",
    "tuning_report",
]

FloatArray = NDArray[np.float64]

#: The first tuning seed: tuning episodes use seeds 5000, 5001, ...
TUNING_SEED = 5000

_FEASIBLE = "feasible"
_WARM = "warm_step_ms"
_COSTS = "costs"

#: The shipping rule, as the provenance of an exported cell states it.
RULE = (
    "the cheapest (lowest warm step on one thread) of the candidates whose tuning-seed "
    "CVaR(0.9) lies inside the best one's 90 % bootstrap interval"
)


def _optuna() -> Any:
    """Import Optuna, or say how to install it."""
    try:
        return importlib.import_module("optuna")
    except ImportError as error:
        message = "rs3kit tune needs Optuna: pip install 'rs3kit[tune]'"
        raise ImportError(message) from error


def budget_ms(system: str) -> float:
    """The real-time budget of one control step: the model's time step.

    Parameters
    ----------
    system : {"pendulum", "cartpole"}
        The task.

    Returns
    -------
    float
        Milliseconds (50 for the pendulum, 20 for the cart-pole).
    """
    models = {"pendulum": Pendulum, "cartpole": CartPole}
    if system not in models:
        message = f"system must be 'pendulum' or 'cartpole', got {system!r}"
        raise ValueError(message)
    return 1e3 * models[system]().dt


@dataclass(frozen=True)
class TuningStudy:
    """What one study tunes.

    Parameters
    ----------
    system : {"pendulum", "cartpole"}
        The task.
    noise : float
        The plant's control-noise standard deviation.
    policy : {"open_loop", "linear_feedback"}
        The policy class.
    noise_model : {"clipped", "unclipped"}
        The plant's noise model (and the controller's scenarios').
    episodes : int
        Tuning episodes per trial (seeds ``seed, seed + 1, ...``).
    seed : int, default TUNING_SEED
        The first tuning seed.
    budget_ms : float, optional
        The warm-step budget (the model's time step by default).
    steps : int, optional
        Episode length (the task's by default: 100 pendulum steps, 150
        cart-pole steps); shorter episodes make quick trial runs.
    """

    system: str
    noise: float
    policy: str
    noise_model: str
    episodes: int
    seed: int = TUNING_SEED
    budget_ms: float | None = None
    steps: int | None = None

    def __post_init__(self) -> None:
        """Validate the fields.

        Raises
        ------
        ValueError
            If a field is unknown or out of range.
        """
        if self.system not in ("pendulum", "cartpole"):
            message = f"system must be 'pendulum' or 'cartpole', got {self.system!r}"
            raise ValueError(message)
        if self.policy not in POLICIES:
            message = f"policy must be one of {POLICIES}, got {self.policy!r}"
            raise ValueError(message)
        object.__setattr__(self, "noise", check_real(self.noise, "noise", low=0.0))
        check_noise_model(self.noise_model)
        check_positive_int(self.episodes, "episodes")
        check_positive_int(self.seed, "seed", minimum=0)
        if self.budget_ms is None:
            object.__setattr__(self, "budget_ms", budget_ms(self.system))
        check_real(self.budget_ms, "budget_ms", low=0.0, low_open=True)
        if self.steps is not None:
            check_positive_int(self.steps, "steps")

    @property
    def name(self) -> str:
        """The default study name, e.g. ``"pendulum-3.0-open_loop-unclipped"``.

        Returns
        -------
        str
            The name.
        """
        return f"{self.system}-{self.noise}-{self.policy}-{self.noise_model}"

    def attributes(self) -> dict[str, Any]:
        """What the study stores about itself (checked when it resumes).

        Returns
        -------
        dict
            The fields.
        """
        return {
            "system": self.system,
            "noise": self.noise,
            "policy": self.policy,
            "noise_model": self.noise_model,
            "episodes": self.episodes,
            "seed": self.seed,
            "budget_ms": self.budget_ms,
            "steps": self.steps,
        }


def suggest_cell(trial: Any, study: TuningStudy) -> CellSettings:
    """Draw one controller from the search space.

    Parameters
    ----------
    trial : optuna.Trial
        The trial.
    study : TuningStudy
        What is tuned (the ranges depend on the system and policy).

    Returns
    -------
    CellSettings
        The controller.
    """
    pendulum = study.system == "pendulum"
    bound = 10.0 if pendulum else 15.0
    horizon = (
        trial.suggest_int("horizon", 4, 30)
        if pendulum
        else trial.suggest_int("horizon", 10, 60, step=5)
    )
    n_iterations = trial.suggest_int("n_iterations", 1, 12)
    power = trial.suggest_categorical("step_power", [0.0, 0.75, 1.0])
    feedback = study.policy == "linear_feedback"
    return CellSettings(
        system=study.system,
        noise=study.noise,
        policy=study.policy,
        horizon=horizon,
        n_samples=trial.suggest_categorical("n_samples", [64, 128, 256, 512, 1024, 2048]),
        n_scenarios=trial.suggest_categorical("n_scenarios", [4, 8, 16, 32, 64]),
        n_iterations=n_iterations,
        first_iterations=trial.suggest_int("first_iterations", 10, 60, step=10),
        kappa=trial.suggest_float("kappa", 0.01, 100.0, log=True),
        sampling_variance=trial.suggest_float("sampling_variance", 0.1, bound**2, log=True),
        gain_variance=trial.suggest_float("gain_variance", 1e-3, 10.0, log=True)
        if feedback
        else 1.0,
        step_scale=trial.suggest_float("step_scale", 0.1, 1.0),
        step_power=float(power),
        polyak_from=trial.suggest_float("polyak_from", 0.0, 0.9),
        sampling="truncated"
        if feedback
        else trial.suggest_categorical("sampling", ["truncated", "clipped"]),
    )


def cell_params(cell: CellSettings) -> dict[str, Any]:
    """The search-space parameters that give a cell (to enqueue it as a trial).

    Parameters
    ----------
    cell : CellSettings
        A cell of the same system and policy as the study's.

    Returns
    -------
    dict
        Optuna parameter values of :func:`suggest_cell`.
    """
    params: dict[str, Any] = {
        "horizon": cell.horizon,
        "n_iterations": cell.n_iterations,
        "step_power": cell.step_power,
        "n_samples": cell.n_samples,
        "n_scenarios": cell.n_scenarios,
        "first_iterations": cell.first_iterations,
        "kappa": cell.kappa,
        "sampling_variance": cell.sampling_variance,
        "step_scale": cell.step_scale,
        "polyak_from": cell.polyak_from,
    }
    if cell.policy == "linear_feedback":
        params["gain_variance"] = cell.gain_variance
    else:
        params["sampling"] = cell.sampling
    return params


def measure_warm_step(setup: ComparisonSetup, *, solves: int = 6, seed: int = TUNING_SEED) -> float:
    """The median time of a warm solve, from the start state, after a first one.

    The first solve runs ``n_iterations`` (not the cold start's
    ``first_iterations``): only the warm solves are timed.

    Parameters
    ----------
    setup : ComparisonSetup
        The setting.
    solves : int, default 6
        Warm solves to time.
    seed : int, default TUNING_SEED
        Seeds the controller.

    Returns
    -------
    float
        Milliseconds.
    """
    warm_only = replace(setup.controller, first_iterations=setup.controller.n_iterations)
    controller = make_controller(replace(setup, controller=warm_only))
    _, controller_seed = episode_streams(seed)
    controller.reset(controller_seed)
    state = np.array(setup.x0)
    controller.act(state)  # the first solve (kernel warm-up), not timed
    times = []
    for _ in range(check_positive_int(solves, "solves")):
        start = time.perf_counter()
        controller.act(state)
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


@dataclass(frozen=True)
class RuleChoice:
    """What the shipping rule chose among candidate controllers of one cell.

    The rule (:func:`cheapest_within_best`): among the candidates whose
    tuning-seed CVaR lies inside the bootstrap interval of the best one's
    (the lowest), the cheapest (the lowest warm step).

    Parameters
    ----------
    chosen : int
        Index of the chosen candidate.
    best : int
        Index of the candidate with the lowest CVaR.
    cvar : ndarray of shape (C,)
        Every candidate's CVaR of its episode costs.
    interval : tuple of float
        The best one's percentile-bootstrap interval ``(low, high)``.
    inside : ndarray of shape (C,)
        Whether each candidate's CVaR lies inside it (booleans).
    step_ms : ndarray of shape (C,)
        Every candidate's warm step (the cost the rule minimises).
    """

    chosen: int
    best: int
    cvar: FloatArray
    interval: tuple[float, float]
    inside: NDArray[np.bool_]
    step_ms: FloatArray


def cheapest_within_best(
    costs: Any,
    step_ms: Any,
    *,
    gamma: float = 0.9,
    level: float = 0.9,
    resamples: int = 2000,
    seed: int = 0,
) -> RuleChoice:
    """The shipping rule: the cheapest candidate whose CVaR is inside the best one's interval.

    Each candidate's CVaR(``gamma``) is computed over its episode costs on
    the tuning seeds; the best candidate is the one with the lowest, and its
    ``level`` percentile-bootstrap interval (episodes resampled,
    :func:`rs3kit.experiments.sweep.bootstrap_interval`) says which other
    CVaRs are not distinguishable from it on these episodes. Of those inside
    the interval (the best always is), the one with the lowest warm step is
    chosen; equal warm steps go to the lower CVaR, then the lower index.

    Parameters
    ----------
    costs : array_like of shape (C, E)
        Episode costs of ``C`` candidates on the same ``E`` tuning episodes.
    step_ms : array_like of shape (C,)
        Each candidate's warm step in milliseconds (measured on one thread),
        ``> 0``.
    gamma : float, default 0.9
        The CVaR's level.
    level : float, default 0.9
        The interval's coverage.
    resamples : int, default 2000
        Bootstrap resamples.
    seed : int, default 0
        Seeds the resampling (the choice is reproducible).

    Returns
    -------
    RuleChoice
        The chosen and the best candidate, every CVaR, the interval.

    Raises
    ------
    ValueError
        If ``costs`` is not a non-empty ``(C, E)`` array without NaN,
        ``step_ms`` does not hold ``C`` positive finite times, or a level is
        not in (0, 1).

    Examples
    --------
    Of three candidates on four episodes, the second has the lowest
    CVaR(0.5) (the mean of the two worst); the first is inside its interval
    and five times cheaper; the third is cheaper still but outside:

    >>> costs = [[1.0, 2.0, 3.0, 9.0], [1.0, 2.0, 3.0, 8.0], [1.0, 2.0, 3.0, 30.0]]
    >>> choice = cheapest_within_best(costs, [1.0, 5.0, 0.5], gamma=0.5)
    >>> choice.best, choice.chosen, choice.cvar.tolist(), choice.interval
    (1, 0, [6.0, 5.5, 16.5], (2.0, 8.0))
    """
    table = real_array(costs, "costs")
    if table.ndim != 2 or table.size == 0:
        message = f"costs must be a non-empty (C, E) array, got shape {table.shape}"
        raise ValueError(message)
    check_no_nan(table, "costs")
    steps = real_array(step_ms, "step_ms")
    if steps.shape != (table.shape[0],):
        message = f"step_ms must have shape ({table.shape[0]},), got {steps.shape}"
        raise ValueError(message)
    if not np.all(np.isfinite(steps)) or np.any(steps <= 0):
        message = f"step_ms must be positive and finite, got {steps.tolist()}"
        raise ValueError(message)
    gamma = check_real(gamma, "gamma", low=0.0, high=1.0, low_open=True, high_open=True)
    cvar = np.asarray(CVaR(gamma)(table), dtype=np.float64)
    best = int(np.argmin(cvar))
    return _within_best(
        cvar, table[best], steps, gamma=gamma, level=level, resamples=resamples, seed=seed
    )


def _within_best(
    cvar: FloatArray,
    best_costs: FloatArray,
    steps: FloatArray,
    *,
    gamma: float,
    level: float,
    resamples: int,
    seed: int,
) -> RuleChoice:
    """The rule, given every candidate's CVaR and the best one's episode costs.

    Only the best candidate's episodes are resampled, so candidates known by
    their CVaR alone (a study's trials) can be judged too.
    """
    from rs3kit.experiments.sweep import bootstrap_interval

    risk = CVaR(gamma)
    best = int(np.argmin(cvar))

    def statistic(sample: FloatArray) -> float:
        return float(risk(sample[None])[0])

    low, high = bootstrap_interval(
        best_costs, statistic, level=level, resamples=resamples, seed=seed
    )
    slack = 1e-9 * max(1.0, abs(high))  # the interval's ends, to rounding
    inside = (cvar >= low - slack) & (cvar <= high + slack)
    inside[best] = True  # a percentile interval may miss its own estimate on a few episodes
    ranked = sorted(np.flatnonzero(inside), key=lambda i: (steps[i], cvar[i], i))
    return RuleChoice(
        chosen=int(ranked[0]),
        best=best,
        cvar=cvar,
        interval=(float(low), float(high)),
        inside=inside,
        step_ms=steps,
    )


def _objective(study: TuningStudy, optuna: Any) -> Any:
    """Optuna's objective of a study: CVaR(0.9) of the tuning episodes' costs."""
    budget = float(study.budget_ms or 0.0)

    def measured(trial: Any, milliseconds: float) -> None:
        """Store the warm step and its constraint (feasible at or below 0), once per trial."""
        trial.set_user_attr(_WARM, milliseconds)
        trial.set_user_attr(_FEASIBLE, milliseconds <= budget)
        trial.set_constraint("warm_step_over_budget_ms", milliseconds - budget)

    def objective(trial: Any) -> float:
        trial.set_user_attr("budget_ms", budget)
        cell = suggest_cell(trial, study)
        setup = cell.setup(study.noise, noise_model=study.noise_model)
        if study.steps is not None:
            setup = replace(setup, steps=study.steps)
        probe = measure_warm_step(setup, seed=study.seed)
        if probe > budget:
            measured(trial, probe)
            message = f"warm step {probe:.1f} ms exceeds the budget {budget:.0f} ms"
            raise optuna.TrialPruned(message)
        controller = make_controller(setup)
        costs: list[float] = []
        warm: list[float] = []
        for e in range(study.episodes):
            trajectory = run_episode(setup, controller, study.seed + e)
            costs.append(trajectory.total_cost)
            warm.extend(trajectory.solve_times[1:].tolist())
            value = float(CVaR(0.9)(np.array(costs)[None])[0])
            trial.report(value, e)
            if trial.should_prune():
                measured(trial, 1e3 * float(np.median(warm)) if warm else probe)
                raise optuna.TrialPruned
        measured(trial, 1e3 * float(np.median(warm)) if warm else probe)
        trial.set_user_attr("mean", float(np.mean(costs)))
        trial.set_user_attr(_COSTS, costs)  # the shipping rule's bootstrap needs them
        return value

    return objective


def _open_study(storage: str, name: str, *, sampler_seed: int | None = None) -> Any:
    """Load (or create) a study with rs3kit's sampler and pruner."""
    optuna = _optuna()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=sampler_seed, n_startup_trials=5, multivariate=True)
    pruner = optuna.pruners.MedianPruner(n_startup_trials=4, n_warmup_steps=3)
    return optuna.create_study(
        storage=storage,
        study_name=name,
        direction="minimize",
        sampler=sampler,
        pruner=pruner,
        load_if_exists=True,
    )


def tune(
    study: TuningStudy,
    trials: int,
    storage: str,
    *,
    name: str | None = None,
    sampler_seed: int | None = None,
    callback: Any = None,
    timeout: float | None = None,
    start_from: CellSettings | None = None,
) -> Any:
    """Run (or resume) a study: ``trials`` more trials, stored in ``storage``.

    Parameters
    ----------
    study : TuningStudy
        What to tune.
    trials : int
        Trials to add.
    storage : str
        An Optuna storage URL, e.g. ``"sqlite:///tuning.db"``.
    name : str, optional
        The study's name (``study.name`` by default).
    sampler_seed : int, optional
        Seeds the TPE sampler (a resumed study continues from its stored
        trials, so only a fresh one repeats exactly).
    callback : callable, optional
        Called as ``callback(study, frozen_trial)`` after every trial.
    timeout : float, optional
        Start no new trial after this many seconds (the running one
        finishes).
    start_from : CellSettings, optional
        The second trial of a new study: :func:`best_cell` of a neighbouring
        study passes on what it found. The first is always the hand
        settings' nearest cell, so a study's best is never worse than them on
        the tuning seeds.

    Returns
    -------
    optuna.Study
        The study, with every stored trial.

    Raises
    ------
    ValueError
        If the stored study was made for another cell, noise model, episode
        count, seed or budget.
    ImportError
        Without Optuna.
    """
    trials = check_positive_int(trials, "trials")
    if timeout is not None:
        timeout = check_real(timeout, "timeout", low=0.0, low_open=True)
    optuna_study = _open_study(storage, name or study.name, sampler_seed=sampler_seed)
    wanted = study.attributes()
    stored = {key: optuna_study.user_attrs.get(key) for key in wanted}
    if all(value is None for value in stored.values()):
        for key, value in wanted.items():
            optuna_study.set_user_attr(key, value)
    elif stored != wanted:
        differ = {k: (stored[k], wanted[k]) for k in wanted if stored[k] != wanted[k]}
        message = (
            f"the stored study {optuna_study.study_name!r} was made for other settings "
            f"(stored, asked): {differ}; choose another --study name"
        )
        raise ValueError(message)
    if not optuna_study.trials:
        hand = load_settings("hand").cell(study.system, study.noise, study.policy)
        for first in (hand, start_from):
            if first is None:
                continue
            if (first.system, first.policy) != (study.system, study.policy):
                message = (
                    f"start_from is a {first.system} {first.policy} cell; the study tunes "
                    f"{study.system} with {study.policy}"
                )
                raise ValueError(message)
            optuna_study.enqueue_trial(cell_params(first), skip_if_exists=True)
    optuna = _optuna()
    objective = _objective(study, optuna)
    previous = os.environ.get("RS3KIT_NUM_THREADS")
    os.environ["RS3KIT_NUM_THREADS"] = "1"  # the budget is measured on one thread

    try:
        optuna_study.optimize(
            objective,
            n_trials=trials,
            timeout=timeout,
            callbacks=[callback] if callback is not None else None,
            # A trial whose controller raises is stored as failed, with its
            # reason, and the study goes on (the report counts them).
            catch=(ValueError, ArithmeticError),
        )
    finally:
        if previous is None:
            os.environ.pop("RS3KIT_NUM_THREADS", None)
        else:
            os.environ["RS3KIT_NUM_THREADS"] = previous
    return optuna_study


def _complete_feasible(optuna_study: Any) -> list[Any]:
    optuna = _optuna()
    done = optuna_study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    return sorted((t for t in done if t.user_attrs.get(_FEASIBLE, False)), key=lambda t: t.value)


def best_cell(optuna_study: Any, storage: str = "", *, rule: bool = True) -> CellSettings:
    """The trial of a study to ship, as a settings cell with its provenance.

    With ``rule`` (the default) that is the shipping rule's choice
    (:data:`RULE`, :func:`cheapest_within_best`): of the complete feasible
    trials whose CVaR lies inside the 90 % bootstrap interval of the best
    trial's, the one with the lowest warm step. The interval needs the best
    trial's episode costs, which :func:`tune` stores with every complete
    trial (``user_attrs["costs"]``); a study whose best trial lacks them
    (made before they were stored) gives its best trial, and the provenance
    says so.

    Parameters
    ----------
    optuna_study : optuna.Study
        A study made by :func:`tune`.
    storage : str, optional
        Its storage URL (recorded in the provenance).
    rule : bool, default True
        Apply the shipping rule; ``False``: the trial with the lowest CVaR.

    Returns
    -------
    CellSettings
        The cell; its provenance names the trial, its CVaR
        (``objective_cvar``) and warm step, and under the rule the best
        trial, its CVaR and interval.

    Raises
    ------
    ValueError
        If the study has no complete, feasible trial.
    """
    optuna = _optuna()
    ranked = _complete_feasible(optuna_study)
    if not ranked:
        message = f"study {optuna_study.study_name!r} has no complete trial within its budget"
        raise ValueError(message)
    attributes = optuna_study.user_attrs
    best = ranked[0]
    stored = best.user_attrs.get(_COSTS)
    chosen: dict[str, str | int | float | bool] = {"rule": "the lowest CVaR"}
    if rule and stored is not None and len(stored) == attributes["episodes"]:
        choice = _within_best(
            np.array([t.value for t in ranked], dtype=np.float64),
            np.array(stored, dtype=np.float64),
            np.array([t.user_attrs[_WARM] for t in ranked], dtype=np.float64),
            gamma=0.9,
            level=0.9,
            resamples=2000,
            seed=0,
        )
        chosen = {
            "rule": RULE,
            "best_trial": int(best.number),
            "best_cvar": round(float(best.value), 3),
            "best_interval_low": round(choice.interval[0], 3),
            "best_interval_high": round(choice.interval[1], 3),
            "within_interval": int(choice.inside.sum()),
        }
        best = ranked[choice.chosen]
    elif rule:
        chosen["rule"] = "the lowest CVaR (the best trial stores no episode costs to bootstrap)"
    tuning = TuningStudy(
        system=attributes["system"],
        noise=attributes["noise"],
        policy=attributes["policy"],
        noise_model=attributes["noise_model"],
        episodes=attributes["episodes"],
        seed=attributes["seed"],
        budget_ms=attributes["budget_ms"],
        steps=attributes.get("steps"),
    )

    cell = suggest_cell(optuna.trial.FixedTrial(best.params), tuning)
    states = [t.state for t in optuna_study.get_trials(deepcopy=False)]
    infeasible = sum(
        1 for t in optuna_study.get_trials(deepcopy=False) if t.user_attrs.get(_FEASIBLE) is False
    )
    last = tuning.seed + tuning.episodes - 1
    provenance: dict[str, str | int | float | bool] = {
        "study": optuna_study.study_name,
        "storage": Path(storage.removeprefix("sqlite:///")).name if storage else "",
        "trial": int(best.number),
        "trials": len(states),
        "complete": states.count(optuna.trial.TrialState.COMPLETE),
        "pruned": states.count(optuna.trial.TrialState.PRUNED),
        "infeasible": infeasible,
        "tuning_seeds": f"{tuning.seed}-{last}",
        "objective_cvar": round(float(best.value), 3),
        "warm_step_ms": round(float(best.user_attrs[_WARM]), 3),
        "budget_ms": float(tuning.budget_ms or 0.0),
        **chosen,
    }
    return replace(cell, provenance=provenance)


def _rank(cell: CellSettings) -> tuple[int, float]:
    """Order two studies of one cell: more tuning episodes first, then the lower objective.

    A CVaR(0.9) over fewer episodes is a noisier, optimistically chosen
    estimate, so objectives over different episode counts are not compared.
    """
    first, last = (int(seed) for seed in str(cell.provenance["tuning_seeds"]).split("-"))
    return -(last - first + 1), float(cell.provenance["objective_cvar"])


def export_settings(
    storage: str,
    *,
    name: str = "tuned",
    description: str = "",
    noise_model: str = "unclipped",
    studies: list[str] | None = None,
    fallback: Settings | None = None,
    rule: bool = True,
) -> Settings:
    """Build settings from every study in a storage: the trial each ships (:func:`best_cell`).

    Parameters
    ----------
    storage : str
        The Optuna storage URL.
    name : str, default "tuned"
        The settings' name.
    description : str, optional
        Their description.
    noise_model : {"clipped", "unclipped"}, default "unclipped"
        Only studies of this plant noise model; it becomes the file's.
    studies : list of str, optional
        Only these studies (all by default).
    fallback : Settings, optional
        Cells for every Table 1 setting and policy that no study tuned (for
        instance ``load_settings("hand")``), marked ``not tuned`` in their
        provenance.
    rule : bool, default True
        Ship each study's trial by the shipping rule (:data:`RULE`); ``False``:
        its trial with the lowest CVaR.

    Returns
    -------
    Settings
        One cell per tuned cell: of several studies of one cell, the one
        with the most tuning episodes, then the lowest objective; and the
        fallback's.

    Raises
    ------
    ValueError
        If no study qualifies.
    """
    optuna = _optuna()
    check_noise_model(noise_model)
    cells: dict[tuple[str, float, str], CellSettings] = {}
    for summary in optuna.get_all_study_summaries(storage=storage):
        if studies is not None and summary.study_name not in studies:
            continue
        if summary.user_attrs.get("noise_model") != noise_model:
            continue
        loaded = optuna.load_study(study_name=summary.study_name, storage=storage)
        try:
            cell = best_cell(loaded, storage, rule=rule)
        except ValueError:
            continue
        key = (cell.system, cell.noise, cell.policy)
        earlier = cells.get(key)
        if earlier is None or _rank(cell) < _rank(earlier):
            cells[key] = cell
    if not cells:
        message = f"{storage} holds no study of {noise_model} noise with a feasible trial"
        raise ValueError(message)
    if fallback is not None:
        from rs3kit.experiments.table1 import SETTINGS

        for system, noise in SETTINGS:
            for policy in POLICIES:
                if (system, noise, policy) not in cells:
                    cell = fallback.cell(system, noise, policy)
                    provenance = {**cell.provenance, "not_tuned": f"from {fallback.name!r}"}
                    cells[(system, noise, policy)] = replace(
                        cell, noise=noise, provenance=provenance
                    )
    ordered = sorted(cells.values(), key=lambda c: (c.system != "pendulum", c.noise, c.policy))
    stamp = datetime.now(UTC).strftime("%Y-%m-%d")
    return Settings(
        name=name,
        description=description or f"Tuned by rs3kit tune (Optuna TPE), exported {stamp}.",
        noise_model=noise_model,
        cells=tuple(ordered),
    )


def budget_curve(optuna_study: Any) -> tuple[FloatArray, FloatArray]:
    """The lowest CVaR a study reached within each warm-step time.

    Parameters
    ----------
    optuna_study : optuna.Study
        A study made by :func:`tune`.

    Returns
    -------
    step_ms : ndarray of shape (P,)
        Warm-step times of the complete trials that set a new lowest CVaR,
        increasing.
    cvar : ndarray of shape (P,)
        That lowest CVaR, decreasing.
    """
    optuna = _optuna()
    done = optuna_study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    points = sorted((t.user_attrs[_WARM], t.value) for t in done if _WARM in t.user_attrs)
    steps, values, best = [], [], np.inf
    for step, value in points:
        if value < best:
            best = value
            steps.append(step)
            values.append(value)
    return np.array(steps, dtype=np.float64), np.array(values, dtype=np.float64)


def _budget_curve(optuna_study: Any, plt: Any) -> Any:
    """Every complete trial's CVaR against its warm step, the curve and the budget."""
    optuna = _optuna()
    attributes = optuna_study.user_attrs
    done = optuna_study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    points = np.array([(t.user_attrs[_WARM], t.value) for t in done if _WARM in t.user_attrs])
    with plt.style.context("default"):  # Optuna's own plots switch to ggplot
        figure, axes = plt.subplots(figsize=(6.4, 4.0))
        axes.scatter(points[:, 0], points[:, 1], s=14, color="0.55", label="complete trials")
        steps, values = budget_curve(optuna_study)
        budget = attributes.get("budget_ms")
        right = max(float(budget or 0.0), float(points[:, 0].max()))
        axes.step(
            [*steps, right],
            [*values, values[-1]],
            where="post",
            color="C0",
            label="lowest CVaR within the time",
        )
        if budget:
            axes.axvline(budget, color="C3", linestyle="--", label=f"budget {budget:g} ms")
        low = float(values.min())
        top = float(np.percentile(points[:, 1], 75)) if len(points) > 3 else float(values.max())
        paper = PAPER_TABLE1.get(attributes.get("system"), {}).get("RS3", {})
        if attributes.get("noise") in paper:
            cvar = paper[attributes["noise"]][2]
            low, top = min(low, cvar), max(top, cvar)
            axes.axhline(cvar, color="C2", linestyle=":", label=f"paper's RS3 CVaR {cvar}")
        axes.set_xscale("log")
        # Zoom on the best trials (where the curve ends); the worst lie above.
        span = max(top - low, 1e-3 * max(abs(low), 1.0))
        axes.set_ylim(low - 0.15 * span, top + 0.3 * span)
        above = int((points[:, 1] > top + 0.3 * span).sum())
        if above:
            axes.text(
                0.02,
                0.97,
                f"{above} trials above the plot",
                transform=axes.transAxes,
                va="top",
                fontsize=8,
                color="0.4",
            )
        axes.set_xlabel("warm step (ms, one thread)")
        axes.set_ylabel("CVaR(0.9) on the tuning seeds")
        axes.set_title(f"{optuna_study.study_name}: budget curve")
        axes.grid(alpha=0.3)
        axes.legend(fontsize=8)
    return figure


def tuning_report(storage: str, out: Path, *, studies: list[str] | None = None) -> str:
    """The best trials of every study, its budget curve, Optuna's importance and history plots.

    Parameters
    ----------
    storage : str
        The Optuna storage URL.
    out : pathlib.Path
        Folder for ``STUDY-history.png``, ``STUDY-importance.png`` and
        ``STUDY-budget.png`` (every complete trial's CVaR against its warm
        step, with the lowest CVaR reached within each step time: the budget
        curve).
    studies : list of str, optional
        Only these studies (all by default).

    Returns
    -------
    str
        The text report (the five best feasible trials of each study).
    """
    optuna = _optuna()
    import warnings

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from optuna.visualization.matplotlib import plot_optimization_history, plot_param_importances

    out.mkdir(parents=True, exist_ok=True)
    lines = []
    summaries = optuna.get_all_study_summaries(storage=storage)
    chosen = [s for s in summaries if studies is None or s.study_name in studies]
    if not chosen:
        message = f"{storage} holds no study" + (f" named {studies}" if studies else "")
        raise ValueError(message)
    for summary in chosen:
        loaded = optuna.load_study(study_name=summary.study_name, storage=storage)
        trials = loaded.get_trials(deepcopy=False)
        states = [t.state.name.lower() for t in trials]
        infeasible = sum(1 for t in trials if t.user_attrs.get(_FEASIBLE) is False)
        budget = loaded.user_attrs.get("budget_ms")
        lines.append(
            f"study {loaded.study_name}: {len(trials)} trials ({states.count('complete')} "
            f"complete, {states.count('pruned')} pruned, {infeasible} over the "
            f"{budget} ms budget, {states.count('fail')} failed)"
        )
        ranked = _complete_feasible(loaded)
        for trial in ranked[:5]:
            shown = ", ".join(
                f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                for k, v in sorted(trial.params.items())
            )
            lines.append(
                f"  #{trial.number:<4} CVaR {trial.value:8.2f}  mean "
                f"{trial.user_attrs.get('mean', float('nan')):8.2f}  warm step "
                f"{trial.user_attrs[_WARM]:6.1f} ms  {shown}"
            )
        if not ranked:
            lines.append("  no complete trial within the budget yet")
            continue
        safe = loaded.study_name.replace("/", "_")
        plots = [("history", plot_optimization_history, "optimisation history")]
        if len(ranked) >= 2:
            plots.append(("importance", plot_param_importances, "parameter importance (fANOVA)"))
        for suffix, plot, title in plots:
            # Optuna marks its matplotlib plots experimental and switches the style to
            # ggplot: the context restores the caller's style afterwards.
            with warnings.catch_warnings(), plt.style.context("default"):
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                axes = plot(loaded)
                for where in ("left", "right"):  # Optuna's own titles
                    axes.set_title("", loc=where)
                axes.set_title(f"{loaded.study_name}: {title}")
                axes.figure.savefig(out / f"{safe}-{suffix}.png", dpi=110, bbox_inches="tight")
                plt.close(axes.figure)
        figure = _budget_curve(loaded, plt)
        figure.savefig(out / f"{safe}-budget.png", dpi=110, bbox_inches="tight")
        plt.close(figure)
    return "\n".join(lines)
