"""``rs3kit run``'s summary.json and printed figures, recomputed here from the episodes it wrote.

The run is small (20 episodes of 40 steps, a few seconds) but its episodes
differ: some end upright and some do not, and VaR, CVaR and the worst case
differ at its level 0.8, so a summary that swapped a statistic, counted the
wrong episodes or used another level would not match. Every figure is
recomputed from the ``episode_*.npz`` files (through
:meth:`rs3kit.sim.Trajectory.load`) and ``config.toml`` with the plain-Python
references of ``tests/test_statistics_reference.py``; the episodes themselves
are checked against the pendulum's equations, the appendix cost and the
documented plant stream (``episode_streams``).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re
import statistics
import tomllib
from pathlib import Path

import numpy as np
import pytest

from rs3kit.cli import main
from rs3kit.sim import Trajectory
from tests.test_statistics_reference import (
    reference_cvar,
    reference_mean,
    reference_smoothness,
    reference_var,
    reference_wrap,
)

EPISODES, STEPS, SEED, GAMMA, NOISE = 20, 40, 2001, 0.8, 5.0


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """One small run (the hand settings, which the tuning does not move): folder, stdout."""
    out = tmp_path_factory.mktemp("summary") / "run"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(io.StringIO()):
        code = main(
            [
                "run",
                "pendulum",
                "--settings",
                "hand",
                "--episodes",
                str(EPISODES),
                "--steps",
                str(STEPS),
                "--seed",
                str(SEED),
                "--noise",
                str(NOISE),
                "--gamma",
                str(GAMMA),
                "--samples",
                "64",
                "--scenarios",
                "10",  # CVaR(0.8) and CVaR(0.9) of 10 scenarios differ (of 4, both are the max)
                "--iterations",
                "1",
                "--no-figures",
                "--out",
                str(out),
            ]
        )
    assert code == 0
    return out, printed.getvalue()


def _pendulum_step(x: list[float], u: float, g: float, m: float, length: float) -> list[float]:
    """Gymnasium's semi-implicit Euler step of the pendulum (dt = 0.05), written out."""
    dt = 0.05
    speed = x[1] + (3 * g / (2 * length) * math.sin(x[0]) + 3.0 / (m * length**2) * u) * dt
    return [x[0] + speed * dt, speed]


def _quadratic(x: list[float], q: list[float], angles: list[int]) -> float:
    error = [reference_wrap(v) if i in angles else v for i, v in enumerate(x)]
    return math.fsum(w * e * e for w, e in zip(q, error, strict=True))


def _episodes(out: Path) -> list[Trajectory]:
    files = sorted(out.glob("episode_*.npz"))
    assert [f.name for f in files] == [f"episode_{i:03d}.npz" for i in range(EPISODES)]
    return [Trajectory.load(f) for f in files]


def _independent_costs(out: Path) -> list[float]:
    """Each episode's cost from its states and applied controls, and the cost in config.toml."""
    task = tomllib.loads((out / "config.toml").read_text())["task"]
    q, r, angles = task["q"], task["r"], task["angles"]
    costs = []
    for trajectory in _episodes(out):
        states, controls = trajectory.states.tolist(), trajectory.controls.tolist()
        running = [
            _quadratic(x, q, angles) + math.fsum(w * v * v for w, v in zip(r, u, strict=True))
            for x, u in zip(states[:-1], controls, strict=True)
        ]
        np.testing.assert_allclose(trajectory.running_costs, running, rtol=1e-12)
        terminal = _quadratic(states[-1], q, angles)
        assert trajectory.terminal_cost == pytest.approx(terminal, rel=1e-12)
        costs.append(math.fsum(running) + terminal)
        assert trajectory.total_cost == pytest.approx(costs[-1], rel=1e-12)
    return costs


def _timing(trajectories: list[Trajectory]) -> dict[str, float]:
    """The step-time figures a summary gives, in milliseconds, from the recorded solve times."""
    warm = [s for t in trajectories for s in t.solve_times[1:].tolist()]  # each first is cold
    first = [float(t.solve_times[0]) for t in trajectories]
    return {
        "warm_step_ms": 1e3 * math.fsum(warm) / len(warm),
        "warm_step_median_ms": 1e3 * statistics.median(warm),
        "first_step_ms": 1e3 * math.fsum(first) / len(first),
    }


def test_the_episodes_follow_the_pendulum_the_plant_noise_and_the_start(run) -> None:
    out, _ = run
    config = tomllib.loads((out / "config.toml").read_text())
    task = config["task"]
    assert (task["steps"], task["noise"], task["gamma"]) == (STEPS, NOISE, GAMMA)
    for index, trajectory in enumerate(_episodes(out)):
        assert trajectory.states.shape == (STEPS + 1, 2)
        assert trajectory.controls.shape == trajectory.planned_controls.shape == (STEPS, 1)
        assert trajectory.solve_times.shape == (STEPS,)
        assert trajectory.states[0].tolist() == task["x0"]
        # The documented plant stream: the first of SeedSequence(seed).spawn(2).
        plant = np.random.default_rng(np.random.SeedSequence(SEED + index).spawn(2)[0])
        for k in range(STEPS):
            w = NOISE * float(plant.standard_normal())
            planned = float(trajectory.planned_controls[k, 0])
            clip = lambda v: min(max(v, -10.0), 10.0)  # noqa: E731 (the pendulum's bound)
            applied = clip(planned + w) if task["noise_model"] == "clipped" else clip(planned) + w
            assert trajectory.controls[k, 0] == pytest.approx(applied, rel=1e-12, abs=1e-12)
            following = _pendulum_step(trajectory.states[k].tolist(), applied, 10.0, 1.0, 1.0)
            np.testing.assert_allclose(trajectory.states[k + 1], following, rtol=1e-9, atol=1e-9)


def test_summary_json_is_recomputed_from_the_episodes(run) -> None:
    out, _ = run
    summary = json.loads((out / "summary.json").read_text())
    trajectories = _episodes(out)
    costs = _independent_costs(out)
    assert summary["episodes"] == EPISODES == len(summary["costs"])
    assert summary["seeds"] == list(range(SEED, SEED + EPISODES))
    assert summary["costs"] == pytest.approx(costs, rel=1e-12)
    assert (summary["system"], summary["noise"], summary["gamma"]) == ("pendulum", NOISE, GAMMA)
    assert (summary["risk"], summary["policy"]) == ("cvar", "open_loop")
    assert summary["settings"] == "hand"
    assert summary["mean"] == pytest.approx(reference_mean(costs), rel=1e-12)
    assert summary["VaR"] == pytest.approx(reference_var(costs, GAMMA), rel=1e-12)
    assert summary["CVaR"] == pytest.approx(reference_cvar(costs, GAMMA), rel=1e-12)
    # The figures differ at this level: a swapped statistic would show.
    assert summary["mean"] < summary["VaR"] < summary["CVaR"] < max(costs)
    assert summary["VaR"] != pytest.approx(reference_var(costs, 0.9))
    hold = min(10, STEPS + 1)
    upright = sum(
        all(abs(reference_wrap(theta)) < 0.5 for theta in t.states[-hold:, 0]) for t in trajectories
    )
    ends = [all(abs(reference_wrap(v)) < 0.5 for v in t.states[-hold:, 0]) for t in trajectories]
    # Both outcomes occur, the first and last episodes upright: a constant count, or one
    # that skipped an end, would show.
    assert 0 < upright < EPISODES
    assert ends[0]
    assert ends[-1]
    assert summary["upright"] == upright
    assert f"last {hold} states" in summary["upright_means"]
    change = reference_mean([reference_smoothness(t.planned_controls) for t in trajectories])
    assert summary["smoothness"] == pytest.approx(change, rel=1e-12)
    timing = _timing(trajectories)
    assert "ms_per_step" not in summary
    for name in timing:
        assert summary[name] == pytest.approx(timing[name], rel=1e-12), name
    times = [s for t in trajectories for s in t.solve_times.tolist()]
    assert len(times) == EPISODES * STEPS
    assert summary["wall_time_s"] >= math.fsum(times)  # the solves happen inside the run
    assert summary["config"] == "config.toml"


def test_the_printed_row_is_the_recomputed_figures(run) -> None:
    out, printed = run
    trajectories = _episodes(out)
    costs = _independent_costs(out)
    lines = printed.splitlines()
    header = next(i for i, line in enumerate(lines) if line.split()[:1] == ["mean"])
    labels = re.findall(
        r"mean|VaR \S+|CVaR \S+|upright|\|du\||ms/step|warm ms|wall s", lines[header]
    )
    assert labels[:5] == ["mean", "VaR 0.8", "CVaR 0.8", "upright", "|du|"]
    assert labels[5] == "warm ms"
    assert labels[6:] == ["wall s"]
    mean, var, cvar, upright, du, ms, wall = lines[header + 1].split()
    hold = min(10, STEPS + 1)
    count = sum(
        all(abs(reference_wrap(theta)) < 0.5 for theta in t.states[-hold:, 0]) for t in trajectories
    )
    assert mean == f"{reference_mean(costs):.1f}"
    assert var == f"{reference_var(costs, GAMMA):.1f}"
    assert cvar == f"{reference_cvar(costs, GAMMA):.1f}"
    assert upright == f"{count}/{EPISODES}"
    smooth = reference_mean([reference_smoothness(t.planned_controls) for t in trajectories])
    assert du == f"{smooth:.2f}"
    timing = _timing(trajectories)
    assert ms == f"{timing['warm_step_ms']:.1f}"
    summary = json.loads((out / "summary.json").read_text())
    assert wall == f"{summary['wall_time_s']:.1f}"
    first = re.search(r"the first took (\S+) ms", printed)
    assert first is not None, "the run does not say what its first (cold) solve took"
    assert first.group(1) == f"{timing['first_step_ms']:.0f}"
    assert "CVaR(0.8)" in lines[0]
    assert f"{EPISODES} episodes of {STEPS} steps from seed {SEED}" in lines[0]


def test_the_run_is_the_api_run_of_its_config_with_the_cvar_at_its_level(run) -> None:
    """The episodes are those of ``run_setup`` on config.toml's setting, risk CVaR(gamma)."""
    from rs3kit.experiments import run_setup
    from rs3kit.experiments.config import load_run_config
    from rs3kit.risk import CVaR

    out, _ = run
    config = load_run_config(out / "config.toml")
    assert (config.episodes, config.seed, config.risk) == (EPISODES, SEED, "cvar")
    assert config.setup.gamma == GAMMA
    evaluation, _ = run_setup(config.setup, EPISODES, risk=CVaR(GAMMA), seed=SEED)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["costs"] == evaluation.costs.tolist()  # bit for bit
    # At another level the controller plans otherwise: the level reached it.
    other, _ = run_setup(config.setup, 3, risk=CVaR(0.9), seed=SEED)
    assert other.costs.tolist() != summary["costs"][:3]
