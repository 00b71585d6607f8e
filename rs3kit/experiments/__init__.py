"""The paper's experiments as declarative settings, runners and reports.

:mod:`~rs3kit.experiments.comparison` and :mod:`~rs3kit.experiments.table1`
hold the comparison of Table 1, :mod:`~rs3kit.experiments.settings` its
controllers as files and :mod:`~rs3kit.experiments.tuning` the Optuna
studies that find them; :mod:`~rs3kit.experiments.config` the
configuration of one ``rs3kit run`` as a file;
:mod:`~rs3kit.experiments.gym_pendulum` RS3 on gymnasium's own
``Pendulum-v1``; :mod:`~rs3kit.experiments.risk_tasks` tasks where risk
matters; :mod:`~rs3kit.experiments.belief` the
belief-space experiments (RS3 on a particle filter's belief);
:mod:`~rs3kit.experiments.sweep` and :mod:`~rs3kit.experiments.report` the
Monte-Carlo sweeps on any executor (a process pool, Dask) with a resumable
store, and the reports built from it.
"""

from rs3kit.experiments.belief import (
    BELIEF_SETUPS,
    BeliefRun,
    BeliefSetup,
    belief_streams,
    make_belief_loop,
    run_belief,
    run_belief_episode,
    write_runs,
)
from rs3kit.experiments.comparison import (
    PAPER_TABLE1,
    RISKS,
    TASKS,
    ComparisonSetup,
    cartpole_setup,
    make_controller,
    make_model,
    pendulum_setup,
    run_episode,
    run_setup,
    task_setup,
)
from rs3kit.experiments.config import (
    RunConfig,
    load_run_config,
    read_run_config,
    run_config_toml,
    with_overrides,
)
from rs3kit.experiments.gym_pendulum import (
    PENDULUM_V1_COST,
    PendulumV1Result,
    pendulum_v1_controller,
    run_pendulum_v1,
)
from rs3kit.experiments.policies import (
    FeedbackComparison,
    NeuralTraining,
    NeuralTrainingResult,
    compare_feedback,
    pendulum_network,
    swing_up_rate,
    train_neural_pendulum,
)
from rs3kit.experiments.report import ReportRow, summarise, write_report
from rs3kit.experiments.risk_tasks import (
    RISK_METHODS,
    RISK_TASKS,
    RiskTask,
    RiskTaskResult,
    plant_parameters,
    risk_controller,
    run_risk_task,
)
from rs3kit.experiments.settings import (
    DEFAULT_SETTINGS,
    PACKAGED,
    POLICIES,
    CellSettings,
    Settings,
    load_settings,
    settings_toml,
)
from rs3kit.experiments.sweep import (
    METHODS,
    EpisodeTask,
    ResultStore,
    SweepSummary,
    bootstrap_interval,
    dask_executor,
    run_sweep,
    run_task,
    table1_tasks,
)
from rs3kit.experiments.table1 import (
    SETTINGS,
    Table1Row,
    format_table1,
    reproduce_table1,
    sdpg_evaluations,
    sdpg_rows,
)
from rs3kit.experiments.tuning import (
    TUNING_SEED,
    TuningStudy,
    best_cell,
    budget_curve,
    budget_ms,
    cell_params,
    export_settings,
    measure_warm_step,
    suggest_cell,
    tune,
    tuning_report,
)

__all__ = [
    "BELIEF_SETUPS",
    "DEFAULT_SETTINGS",
    "METHODS",
    "PACKAGED",
    "PAPER_TABLE1",
    "PENDULUM_V1_COST",
    "POLICIES",
    "RISKS",
    "RISK_METHODS",
    "RISK_TASKS",
    "SETTINGS",
    "TASKS",
    "TUNING_SEED",
    "BeliefRun",
    "BeliefSetup",
    "CellSettings",
    "ComparisonSetup",
    "EpisodeTask",
    "FeedbackComparison",
    "NeuralTraining",
    "NeuralTrainingResult",
    "PendulumV1Result",
    "ReportRow",
    "ResultStore",
    "RiskTask",
    "RiskTaskResult",
    "RunConfig",
    "Settings",
    "SweepSummary",
    "Table1Row",
    "TuningStudy",
    "belief_streams",
    "best_cell",
    "bootstrap_interval",
    "budget_curve",
    "budget_ms",
    "cartpole_setup",
    "cell_params",
    "compare_feedback",
    "dask_executor",
    "export_settings",
    "format_table1",
    "load_run_config",
    "load_settings",
    "make_belief_loop",
    "make_controller",
    "make_model",
    "measure_warm_step",
    "pendulum_network",
    "pendulum_setup",
    "pendulum_v1_controller",
    "plant_parameters",
    "read_run_config",
    "reproduce_table1",
    "risk_controller",
    "run_belief",
    "run_belief_episode",
    "run_config_toml",
    "run_episode",
    "run_pendulum_v1",
    "run_risk_task",
    "run_setup",
    "run_sweep",
    "run_task",
    "sdpg_evaluations",
    "sdpg_rows",
    "settings_toml",
    "suggest_cell",
    "summarise",
    "swing_up_rate",
    "table1_tasks",
    "task_setup",
    "train_neural_pendulum",
    "tune",
    "tuning_report",
    "with_overrides",
    "write_report",
    "write_runs",
]
