"""Every tutorial runs in smoke mode (budgets shrunk by RS3KIT_TUTORIAL_SMOKE=1).

Each run also checks at least one figure the tutorial prints against a bound
that a wrong result would break: a pendulum that never swings up, a mass
that misses its target, a search that finds the mean-optimal answer where it
should not, a robot that stops short of its goal or drives through the
obstacle. The bounds hold with a margin in smoke mode, where the budgets are
small; the full runs (the documentation build) do better.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIALS = sorted((ROOT / "tutorials").glob("[0-9][0-9]_*.py"))

# A pendulum episode from hanging down (theta = pi) under the tutorials'
# quadratic cost: the first steps alone cost about 3 pi^2 ~ 30 each, and one
# that never swings up costs thousands. Below 100 the cost is wrong; above
# 400 the swing-up failed or came late.
SWING_UP = (100.0, 400.0)
NUMBER = r"([-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)"


def _figures(pattern: str, stdout: str) -> list[float]:
    """The numbers a printed line holds: ``pattern`` with ``{}`` for each number."""
    regex = re.escape(pattern).replace(r"\{\}", NUMBER)
    regex = re.sub(r"(\\ )+", r"\\s+", regex)  # column alignment may pad with spaces
    found = re.search(regex, stdout)
    assert found is not None, f"the tutorial no longer prints {pattern!r}:\n{stdout}"
    return [float(value) for value in found.groups()]


def _swung_up(cost: float, what: str) -> None:
    low, high = SWING_UP
    assert low < cost < high, f"{what}: cost {cost} outside {SWING_UP}, no swing-up"


def _quickstart(stdout: str) -> None:
    for name in ("CVaR(0.9)", "mean (MPPI)"):
        mean, var, cvar = _figures(name + " mean {} VaR {} CVaR {}", stdout)
        _swung_up(cvar, name)
        # Printed to 0.1: CVaR bounds the mean and the VaR from above.
        assert max(mean, var) <= cvar + 0.1, f"{name}: the CVaR is below the mean or the VaR"
    angle, from_upright, cost = _figures(
        "final angle {} rad ({} rad from upright), cost {}", stdout
    )
    assert math.isclose(math.remainder(angle, 2 * math.pi), from_upright, abs_tol=2e-3)
    assert abs(from_upright) < 0.5, "the pendulum does not end upright"
    _swung_up(cost, "the detailed episode")


def _custom_model(stdout: str) -> None:
    assert "passes check_dynamics" in stdout
    q, cost, _ = _figures("final q = {}, cost {}, {} ms per control step", stdout)
    assert abs(q - 1.0) < 0.2, "the Duffing mass is not held at q = 1"
    # Doing nothing costs 10 per step (q = 0) over 20 steps, and more.
    assert 0.0 < cost < 150.0


def _custom_risk_and_shape(stdout: str) -> None:
    assert "both pass their contract checks" in stdout
    u = {lam: _figures(f"lam = {lam}: u = {{}}", stdout)[0] for lam in ("0.0", "0.5", "1.0")}
    # The mean-optimal answer is E[xi] = 1; the CVaR(0.9)-optimal one is
    # about 1.7 (README); the blend lies in between.
    assert abs(u["0.0"] - 1.0) < 0.15, u
    assert u["0.0"] < u["0.5"] < u["1.0"], u
    assert 1.4 < u["1.0"] < 2.0, u


def _belief_space(stdout: str) -> None:
    mass, std = _figures("final mass estimate {} +- {} kg", stdout)
    # The prior mean is 5 kg, the truth 2 kg: the filter must have moved
    # towards the truth and must cover it.
    assert 1.0 < mass < 4.0, "the mass estimate did not move from the prior towards 2 kg"
    assert std > 0.0
    assert abs(mass - 2.0) < 3 * std + 0.1, "the belief excludes the true mass"
    for label in ("with estimation: cost {}", "without estimation: cost {}"):
        (cost,) = _figures(label, stdout)
        assert 0.0 < cost < math.inf


def _policies(stdout: str) -> None:
    _, open_loop = _figures("open loop mean {} CVaR(0.9) {}", stdout)
    _, feedback = _figures("feedback mean {} CVaR(0.9) {}", stdout)
    _swung_up(open_loop, "open loop")
    _swung_up(feedback, "feedback")
    assert feedback < open_loop, "feedback should lower the tail (the tutorial's point)"
    if "torch is not installed" not in stdout:
        _, rate = _figures("trained in {} s; upright from {} % of 100 starts", stdout)
        assert rate >= 50, "the trained network swings up from too few starts"


def _paper_table(stdout: str) -> None:
    (cost,) = _figures("one pendulum episode: cost {}", stdout)
    _swung_up(cost, "the episode")


def _numpy_model_and_policy(stdout: str) -> None:
    assert "passes check_dynamics" in stdout
    assert "passes check_policy" in stdout
    assert "SteppedRollout" in stdout, "a numpy model and policy get the stepped rollout"
    (distance,) = _figures("final distance to the goal: {} m", stdout)
    assert distance < 0.2, "the robot stops short of the goal (it starts 3 m away)"
    clearance, _ = _figures(
        "closest approach to the obstacle: {} m (the cost's margin: {} m)", stdout
    )
    assert clearance > 0.0, "the robot drove through the obstacle"
    (cost,) = _figures("episode cost: {}", stdout)
    # Standing still costs 9 per step over 60 steps, and more; the search
    # must beat it by far.
    assert 0.0 < cost < 150.0
    solves, first, last, iterations = _figures(
        "{} solves; the first: best CVaR {} -> {} in {} iterations", stdout
    )
    assert solves == 60, "one solve per control step"
    assert last < first, "the first solve did not improve on its first iteration"
    assert iterations >= 2


def _own_policy_and_gymnasium(stdout: str) -> None:
    assert "rollout: CompiledRollout" in stdout, "the symbolic policy is not fused"
    mean, upright, episodes, change = _figures(
        "rs3kit/Pendulum-v0: mean return {}, {} of {} upright, mean |u_t - u_(t-1)| {}", stdout
    )
    _swung_up(-mean, "the squashed plan on rs3kit/Pendulum-v0")
    assert upright == episodes
    assert change < 4.0, "the squashed plan chatters between the bounds"
    (gym_mean,) = _figures("Pendulum-v1: mean return {} over", stdout)
    # Over its random starts a swing-up scores about -150; not swinging up, below -600.
    assert gym_mean > -300


CHECKS: dict[str, Callable[[str], None]] = {
    "01_quickstart": _quickstart,
    "02_custom_model": _custom_model,
    "03_custom_risk_and_shape": _custom_risk_and_shape,
    "04_belief_space": _belief_space,
    "05_policies": _policies,
    "06_paper_table": _paper_table,
    "07_numpy_model_and_policy": _numpy_model_and_policy,
    "08_own_policy_and_gymnasium": _own_policy_and_gymnasium,
}


def test_the_eight_tutorials_exist() -> None:
    assert [path.name[:2] for path in TUTORIALS] == [f"{i:02d}" for i in range(1, 9)]


def test_every_tutorial_has_a_check_of_its_figures() -> None:
    assert sorted(CHECKS) == [path.stem for path in TUTORIALS]


@pytest.mark.parametrize("path", TUTORIALS, ids=lambda path: path.stem)
def test_tutorial_runs_in_smoke_mode(path: Path, tmp_path: Path) -> None:
    path_entries = [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]
    env = {
        **os.environ,
        "RS3KIT_TUTORIAL_SMOKE": "1",
        "MPLBACKEND": "Agg",
        "PYTHONPATH": os.pathsep.join(path_entries),
    }
    done = subprocess.run(
        [sys.executable, str(path)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip(), "a tutorial prints what it measured"
    # Without a display a tutorial saves its figures, and writes nothing else.
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    pattern = r"saved (\d+) figures? to rs3kit-output/tutorials \(no display\)"
    saved = re.search(pattern, done.stdout)
    if saved is None:
        assert written == [], "a tutorial without figures writes no files"
    else:
        expected = [
            Path("rs3kit-output/tutorials") / f"{path.stem}-{i}.png"
            for i in range(1, int(saved.group(1)) + 1)
        ]
        assert written == sorted(expected)
    CHECKS[path.stem](done.stdout)
