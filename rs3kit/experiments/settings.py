"""Controller settings of the Table 1 cells, as TOML files with their provenance.

A settings file names one controller per cell (system, noise level, policy
class): horizon, ``N``, ``M``, ``K``, the first solve's ``K``, ``kappa``,
the sampling and gain variances, the step schedule, the Polyak fraction and
the sampling of the plans. It also names the plant's noise model it was
chosen under, and for every cell where its values came from (a study of
``rs3kit tune``, its trials and tuning seeds, or a hand search).

Two files ship with rs3kit (:data:`PACKAGED`): ``"hand"``, the settings of
the first build (hand-tuned on 20 tuning episodes), and ``"tuned"``, found by
``rs3kit tune`` (Optuna) and shipped by an explicit rule: of the candidates
run on a cell's tuning seeds, the cheapest whose CVaR lies inside the best
one's bootstrap interval (:func:`rs3kit.experiments.tuning.cheapest_within_best`).
:func:`load_settings` reads either by name, or a file of your own by path;
:func:`settings_toml` writes one.

Examples
--------
>>> hand = load_settings("hand")
>>> hand.setup("pendulum", 3.0).horizon
6
>>> hand.setup("cartpole", 2.0, "linear_feedback").gain_variance
1.0
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields
from functools import cache
from importlib.resources import files
from pathlib import Path

from rs3kit._toml import toml_text
from rs3kit._validation import check_noise_model, check_positive_int, check_real
from rs3kit.experiments.comparison import ComparisonSetup, task_setup
from rs3kit.mpc import RS3Config
from rs3kit.search import ConstantSchedule, PowerSchedule, StepSchedule

__all__ = [
    "DEFAULT_SETTINGS",
    "PACKAGED",
    "POLICIES",
    "CellSettings",
    "Settings",
    "load_settings",
    "settings_toml",
]

#: The settings files that ship with rs3kit, by name.
PACKAGED: tuple[str, ...] = ("hand", "tuned")

#: The settings ``rs3kit run`` and ``rs3kit reproduce table1`` use by default.
DEFAULT_SETTINGS = "tuned"

#: The policy classes of a cell.
POLICIES: tuple[str, ...] = ("open_loop", "linear_feedback")

Provenance = dict[str, str | int | float | bool]


@dataclass(frozen=True)
class CellSettings:
    """The controller of one Table 1 cell.

    Parameters
    ----------
    system : {"pendulum", "cartpole"}
        The task.
    noise : float
        The control-noise standard deviation the settings were chosen for.
    policy : {"open_loop", "linear_feedback"}
        The policy class.
    horizon : int
        Planning horizon ``T`` in steps.
    n_samples, n_scenarios, n_iterations : int
        ``N``, ``M`` and ``K`` (iterations per solve).
    first_iterations : int
        ``K`` of an episode's first solve.
    kappa : float
        Inverse temperature of the exponential shape, ``> 0``.
    sampling_variance : float
        Sampling variance of each planned control (the feed-forward of a
        feedback policy), ``> 0``.
    gain_variance : float
        Sampling variance of each feedback gain (unused by open loop), ``> 0``.
    step_scale : float, default 1.0
        The step size ``a > 0``.
    step_power : float, default 0.0
        ``0``: a constant step ``a``; in ``(0.5, 1]``: ``a / (k + 1)^p``.
    polyak_from : float, default 0.5
        Average the iterates ``k >= int(polyak_from K)`` of a solve, in
        ``[0, 1)``.
    sampling : {"truncated", "clipped"}, default "truncated"
        Truncated Gaussian plans inside the bounds, or Gaussian plans
        clipped to them (open loop only).
    sampling_beta : float, default 0.0
        With ``"clipped"``: 0 white plans, ``> 0`` plans drawn as
        ``1/f^beta`` noise over the horizon (smoother).
    provenance : dict, optional
        Where the values came from (study, trials, seeds, objective).

    Raises
    ------
    ValueError
        If a value is out of its range (see :meth:`setup`, which builds and
        validates the whole setting).
    """

    system: str
    noise: float
    policy: str
    horizon: int
    n_samples: int
    n_scenarios: int
    n_iterations: int
    first_iterations: int
    kappa: float
    sampling_variance: float
    gain_variance: float
    step_scale: float = 1.0
    step_power: float = 0.0
    polyak_from: float = 0.5
    sampling: str = "truncated"
    sampling_beta: float = 0.0
    provenance: Provenance = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        """Validate every value by building the setting once."""
        if self.policy not in POLICIES:
            message = f"policy must be one of {POLICIES}, got {self.policy!r}"
            raise ValueError(message)
        check_real(self.polyak_from, "polyak_from", low=0.0, high=1.0, high_open=True)
        power = check_real(self.step_power, "step_power", low=0.0)
        if power != 0.0 and not 0.5 < power <= 1.0:
            message = f"step_power must be 0 (a constant step) or in (0.5, 1], got {power!r}"
            raise ValueError(message)
        self.setup()

    def schedule(self) -> StepSchedule:
        """The step schedule.

        Returns
        -------
        StepSchedule
            ``ConstantSchedule(step_scale)`` or ``PowerSchedule(step_scale,
            1, step_power)``.
        """
        if self.step_power == 0.0:
            return ConstantSchedule(self.step_scale)
        return PowerSchedule(self.step_scale, offset=1.0, power=self.step_power)

    def setup(self, noise: float | None = None, *, noise_model: str = "clipped") -> ComparisonSetup:
        """The full setting: the paper's task with this controller.

        Parameters
        ----------
        noise : float, optional
            The plant's noise level (the cell's by default).
        noise_model : {"clipped", "unclipped"}, default "clipped"
            The plant's noise model (and the controller's scenarios').

        Returns
        -------
        ComparisonSetup
            The setting.
        """
        config = RS3Config(
            n_samples=check_positive_int(self.n_samples, "n_samples"),
            n_scenarios=check_positive_int(self.n_scenarios, "n_scenarios"),
            n_iterations=check_positive_int(self.n_iterations, "n_iterations"),
            first_iterations=check_positive_int(self.first_iterations, "first_iterations"),
            step_size=self.schedule(),
            polyak_from=self.polyak_from,
        )
        return task_setup(
            self.system,
            self.noise if noise is None else noise,
            horizon=self.horizon,
            controller=config,
            sampling_variance=self.sampling_variance,
            kappa=self.kappa,
            sampling=self.sampling,
            sampling_beta=self.sampling_beta,
            policy=self.policy,
            gain_variance=self.gain_variance,
            noise_model=noise_model,
        )


@dataclass(frozen=True)
class Settings:
    """A settings file: one controller per cell, and the noise model it was chosen under.

    Parameters
    ----------
    name : str
        Its name (``"hand"``, ``"tuned"``, or your own).
    description : str
        What it is, in a sentence.
    noise_model : {"clipped", "unclipped"}
        The plant's noise model the cells were chosen under: the default of
        :meth:`setup`.
    cells : tuple of CellSettings
        The cells; at most one per (system, noise, policy).

    Raises
    ------
    ValueError
        If two cells share a (system, noise, policy), or the noise model is
        unknown.
    """

    name: str
    description: str
    noise_model: str
    cells: tuple[CellSettings, ...]

    def __post_init__(self) -> None:
        """Check the noise model and that the cells are distinct."""
        check_noise_model(self.noise_model)
        keys = [(c.system, c.noise, c.policy) for c in self.cells]
        if len(set(keys)) != len(keys):
            duplicated = sorted({k for k in keys if keys.count(k) > 1})
            message = f"settings {self.name!r} hold more than one cell for {duplicated}"
            raise ValueError(message)

    def cell(self, system: str, noise: float, policy: str = "open_loop") -> CellSettings:
        """The cell of a system, noise level and policy.

        Parameters
        ----------
        system : {"pendulum", "cartpole"}
            The task.
        noise : float
            The noise level; between the file's levels, the nearest one (on
            a log scale, ``log(1 + s)``) is used.
        policy : {"open_loop", "linear_feedback"}, default "open_loop"
            The policy class.

        Returns
        -------
        CellSettings
            The cell.

        Raises
        ------
        KeyError
            If the file has no cell of that system and policy.
        """
        noise = check_real(noise, "noise", low=0.0)
        candidates = [c for c in self.cells if c.system == system and c.policy == policy]
        if not candidates:
            message = f"settings {self.name!r} have no cell for {system} with {policy}"
            raise KeyError(message)
        return min(
            candidates, key=lambda c: (abs(math.log1p(c.noise) - math.log1p(noise)), c.noise)
        )

    def setup(
        self,
        system: str,
        noise: float,
        policy: str = "open_loop",
        *,
        noise_model: str | None = None,
    ) -> ComparisonSetup:
        """The setting of a cell, at the given noise level.

        Parameters
        ----------
        system : {"pendulum", "cartpole"}
            The task.
        noise : float
            The plant's noise level (the cell is the nearest one's).
        policy : {"open_loop", "linear_feedback"}, default "open_loop"
            The policy class.
        noise_model : {"clipped", "unclipped"}, optional
            The plant's noise model; the file's by default.

        Returns
        -------
        ComparisonSetup
            The setting.
        """
        chosen = self.noise_model if noise_model is None else check_noise_model(noise_model)
        return self.cell(system, noise, policy).setup(noise, noise_model=chosen)


_CELL_FIELDS = {f.name: f for f in fields(CellSettings)}


def _parse(data: dict[str, object], origin: str) -> Settings:
    """Settings from a parsed TOML document, with errors that name the file and the key."""
    for key in ("name", "noise_model"):
        if not isinstance(data.get(key), str):
            message = f"{origin}: needs a string {key!r}"
            raise ValueError(message)
    unknown = set(data) - {"name", "description", "noise_model", "cell"}
    if unknown:
        message = f"{origin}: unknown keys {sorted(unknown)}"
        raise ValueError(message)
    raw_cells = data.get("cell", [])
    if not isinstance(raw_cells, list) or not raw_cells:
        message = f"{origin}: needs at least one [[cell]] table"
        raise ValueError(message)
    cells = []
    for index, raw in enumerate(raw_cells):
        where = f"{origin}: cell {index + 1}"
        if not isinstance(raw, dict):
            message = f"{where} is not a table"
            raise ValueError(message)
        unknown = set(raw) - set(_CELL_FIELDS)
        if unknown:
            message = f"{where}: unknown keys {sorted(unknown)} (known: {sorted(_CELL_FIELDS)})"
            raise ValueError(message)
        try:
            cells.append(CellSettings(**raw))  # type: ignore[arg-type]
        except (TypeError, ValueError) as error:
            cell = f"{raw.get('system')} {raw.get('noise')} {raw.get('policy')}"
            message = f"{where} ({cell}): {error}"
            raise ValueError(message) from error
    return Settings(
        name=str(data["name"]),
        description=str(data.get("description", "")),
        noise_model=str(data["noise_model"]),
        cells=tuple(cells),
    )


@cache
def _packaged(name: str) -> Settings:
    text = files("rs3kit.experiments").joinpath("data", f"{name}.toml").read_text()
    return _parse(tomllib.loads(text), f"the packaged settings {name!r}")


def load_settings(source: str | Path = DEFAULT_SETTINGS) -> Settings:
    """Read a settings file: a packaged one by name, or your own by path.

    Parameters
    ----------
    source : str or pathlib.Path, default DEFAULT_SETTINGS
        ``"hand"`` or ``"tuned"`` (:data:`PACKAGED`), or the path of a TOML
        file written like them (:func:`settings_toml`).

    Returns
    -------
    Settings
        The settings, validated.

    Raises
    ------
    ValueError
        If the name is not packaged and no such file exists, the file is not
        TOML, or a value is missing, unknown or out of range (the message
        names the file and the cell).
    """
    if isinstance(source, str) and source in PACKAGED:
        return _packaged(source)
    path = Path(source)
    if not path.is_file():
        message = (
            f"settings {str(source)!r} are neither packaged ({', '.join(PACKAGED)}) nor a file"
        )
        raise ValueError(message)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        message = f"{path} is not valid TOML: {error}"
        raise ValueError(message) from error
    return _parse(data, str(path))


def settings_toml(settings: Settings) -> str:
    """The TOML text of a settings file (what :func:`load_settings` reads back).

    Parameters
    ----------
    settings : Settings
        The settings.

    Returns
    -------
    str
        The file's text.
    """
    cells = []
    for cell in settings.cells:
        table: dict[str, object] = {
            name: getattr(cell, name) for name in _CELL_FIELDS if name != "provenance"
        }
        if cell.provenance:
            table["provenance"] = dict(cell.provenance)
        cells.append(table)
    document = {
        "name": settings.name,
        "description": settings.description,
        "noise_model": settings.noise_model,
        "cell": cells,
    }
    return toml_text(document)
