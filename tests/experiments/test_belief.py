"""The adaptive loop: RS3 on an estimator's belief, and the paper's belief-space experiments."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from rs3kit.cli import main
from rs3kit.estimation import StateFeedback
from rs3kit.exceptions import TailWarning
from rs3kit.experiments import make_controller, pendulum_setup
from rs3kit.experiments.belief import BELIEF_SETUPS, run_belief_episode
from rs3kit.scenarios import BeliefScenarios
from rs3kit.sim import Trajectory, episode_streams, simulate


def test_a_perfect_state_feedback_belief_reproduces_the_known_state_loop() -> None:
    """Sensing the true state exactly, the belief loop is the plain loop, bit for bit."""
    setup = pendulum_setup(noise=1.0, settings="hand")
    plain = make_controller(setup)
    model = plain.dynamics
    estimator = StateFeedback(model.nx, model.nu, model.nominal_parameters)
    believing = make_controller(setup)
    believing.scenarios = BeliefScenarios(estimator, [1.0])
    runs = []
    for controller, extra in ((plain, {}), (believing, {"estimator": estimator})):
        plant_rng, seed = episode_streams(7)
        if extra:
            extra["estimator_rng"] = np.random.default_rng(0)
        runs.append(
            simulate(
                model,
                controller,
                setup.cost(),
                np.array(setup.x0),
                30,
                rng=plant_rng,
                control_noise=[1.0],
                seed=seed,
                **extra,  # type: ignore[arg-type]
            )
        )
    np.testing.assert_array_equal(runs[0].states, runs[1].states)
    np.testing.assert_array_equal(runs[0].controls, runs[1].controls)
    np.testing.assert_array_equal(runs[1].belief_mean, runs[1].states)
    assert runs[0].belief_mean is None


def test_belief_trajectory_round_trips_through_npz(tmp_path: Path) -> None:
    trajectory = Trajectory(
        states=np.zeros((3, 2)),
        controls=np.zeros((2, 1)),
        running_costs=np.ones(2),
        terminal_cost=1.0,
        total_cost=3.0,
        solve_times=np.zeros(2),
        measurements=np.ones((3, 2)),
        belief_mean=np.full((3, 3), 2.0),
        belief_std=np.full((3, 3), 0.5),
    )
    trajectory.save(tmp_path / "t.npz")
    loaded = Trajectory.load(tmp_path / "t.npz")
    for name in ("measurements", "belief_mean", "belief_std"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(trajectory, name))


def test_simulate_needs_an_estimator_stream() -> None:
    setup = pendulum_setup(noise=1.0, settings="hand")
    controller = make_controller(setup)
    model = controller.dynamics
    with pytest.raises(ValueError, match="estimator_rng"):
        simulate(
            model,
            controller,
            setup.cost(),
            np.array(setup.x0),
            3,
            rng=np.random.default_rng(0),
            estimator=StateFeedback(2, 1, model.nominal_parameters),
        )


def test_adaptive_pendulum_learns_the_mass_and_beats_the_wrong_prior() -> None:
    """Paper section 5.2: true mass 2 kg, prior N(5, 4), sensor noise N(0, 1).

    Documented margin (docs/experiments.md): over seeds 2000-2002 the mean
    final mass estimate is within 10 % of 2 kg and the adaptive episodes cost
    on average at most 0.7 times the episodes planned with the prior mean.
    (One episode is too noisy to test: over seeds 2000-2019 the ratio runs
    from 0.29 to 1.09, mean 0.57.)
    """
    setup = BELIEF_SETUPS["pendulum-mass"]
    ratios, masses = [], []
    for seed in (2000, 2001, 2002):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # the filter must not degenerate
            warnings.simplefilter("ignore", TailWarning)  # the paper's M = 16 under CVaR(0.9)
            adaptive = run_belief_episode(setup, estimate=True, seed=seed)
        fixed = run_belief_episode(setup, estimate=False, seed=seed)
        assert adaptive.belief_mean is not None
        masses.append(adaptive.belief_mean[-1, 2])
        ratios.append(adaptive.total_cost / fixed.total_cost)
    assert abs(np.mean(masses) - 2.0) < 0.2  # within 10 %
    assert np.mean(ratios) < 0.7
    assert fixed.belief_mean is not None
    assert fixed.belief_mean.shape[1] == 2  # no parameter in the belief


def test_every_experiment_is_declared_completely() -> None:
    assert len(BELIEF_SETUPS) == 9
    for setup in BELIEF_SETUPS.values():
        model = setup.model()
        assert len(setup.x0_mean) == len(setup.x0_variance) == model.nx
        assert len(setup.sensor_variance) == model.nx
        assert len(setup.control_noise) == model.nu
        assert len(setup.process_noise_tracking) == model.nx
        assert len(setup.process_noise_no_est) >= model.nx
        if setup.case == "parameter":
            assert len(setup.process_noise_est) == model.nx + len(setup.prior)
            assert set(setup.prior) == set(setup.true_parameters)


def test_reproduce_belief_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    code = main(["reproduce", "belief", "pendulum-initial", "--episodes", "1", "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "pendulum-initial" in printed
    results = json.loads((out / "belief" / "pendulum-initial" / "results.json").read_text())
    assert [run["estimate"] for run in results] == [True, False]
    for run in results:
        assert len(run["costs"]) == 1
        assert np.isfinite(run["costs"][0])
    for name in ("belief_with.png", "belief_without.png", "trajectories_with.png", "with_000.npz"):
        assert (out / "belief" / "pendulum-initial" / name).stat().st_size > 0
    loaded = Trajectory.load(out / "belief" / "pendulum-initial" / "with_000.npz")
    assert loaded.belief_std is not None


def test_reproduce_belief_rejects_unknown_names(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as error:
        main(["reproduce", "belief", "pendulum-typo"])
    assert error.value.code == 2
    message = capsys.readouterr().err.strip()
    assert message.count("\n") == 0
    assert "pendulum-mass" in message
