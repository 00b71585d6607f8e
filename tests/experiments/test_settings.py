"""The comparison settings build the controllers they describe."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rs3kit.experiments import (
    PAPER_TABLE1,
    POLICIES,
    SETTINGS,
    cartpole_setup,
    load_settings,
    make_controller,
    pendulum_setup,
    settings_toml,
)
from rs3kit.sampling import Gaussian, TruncatedGaussian


def test_settings_follow_the_paper_appendix() -> None:
    pendulum, cartpole = pendulum_setup(2.0), cartpole_setup(0.3)
    assert pendulum.q == (3.0, 0.01)
    assert pendulum.r == (0.01,)
    assert pendulum.x0 == (-np.pi, 0.0)
    assert cartpole.q == (0.01, 0.1, 1.0, 0.1)
    assert cartpole.r == (0.001,)
    assert cartpole.x0 == (0.0, 0.0, -np.pi, 0.0)
    assert pendulum.gamma == cartpole.gamma == 0.9
    assert {(s, n) for s, table in PAPER_TABLE1.items() for n in table["RS3"]} == set(SETTINGS)


@pytest.mark.parametrize(
    ("sampling", "kind"), [("truncated", TruncatedGaussian), ("clipped", Gaussian)]
)
def test_sampling_choice(sampling: str, kind: type) -> None:
    setup = replace(pendulum_setup(1.0), sampling=sampling)
    controller = make_controller(setup)
    assert isinstance(controller.distribution_, kind)
    u, _ = controller.act(np.array(setup.x0))
    assert -10.0 <= u[0] <= 10.0
    with pytest.raises(ValueError, match="sampling"):
        make_controller(replace(setup, sampling="uniform"))


def test_the_hand_settings_are_the_first_builds_and_cover_every_cell() -> None:
    hand = load_settings("hand")
    assert hand.noise_model == "clipped"
    for system, noise in SETTINGS:
        for policy in POLICIES:
            cell = hand.cell(system, noise, policy)
            assert (cell.system, cell.noise, cell.policy) == (system, noise, policy)
            assert cell.provenance["source"].startswith("hand search")
    pendulum = pendulum_setup(3.0, settings="hand")
    assert (pendulum.horizon, pendulum.controller.n_samples) == (6, 128)
    assert pendulum.controller.n_scenarios == 16
    low = pendulum_setup(2.0, settings="hand")
    assert (low.horizon, low.controller.n_samples, low.controller.n_scenarios) == (10, 256, 8)
    cart = cartpole_setup(1.0, settings="hand", policy="linear_feedback")
    assert (cart.horizon, cart.sampling_variance, cart.gain_variance) == (40, 9.0, 1.0)
    assert pendulum_setup(2.0, policy="linear_feedback", settings="hand").gain_variance == 0.1
    for setup in (pendulum, low, cart):
        assert setup.controller.n_iterations == 4
        assert setup.controller.first_iterations == 40
        assert setup.controller.polyak_from == 0.5
        assert setup.kappa == 1.0


def test_a_noise_between_cells_takes_the_nearest_and_the_noise_model_can_be_chosen() -> None:
    hand = load_settings("hand")
    assert hand.cell("pendulum", 0.0).noise == 0.3
    assert hand.cell("pendulum", 2.4).noise == 2.0
    assert hand.cell("pendulum", 2.6).noise == 3.0
    assert hand.cell("cartpole", 9.0).noise == 2.0
    setup = hand.setup("pendulum", 2.6, noise_model="unclipped")
    assert (setup.noise, setup.noise_model, setup.horizon) == (2.6, "unclipped", 6)
    assert make_controller(setup).rollout.noise_model == "unclipped"
    assert make_controller(hand.setup("pendulum", 2.6)).rollout.noise_model == "clipped"


def test_settings_round_trip_through_toml(tmp_path: Path) -> None:
    hand = load_settings("hand")
    path = tmp_path / "copy.toml"
    path.write_text(settings_toml(hand))
    copy = load_settings(path)
    assert copy == hand
    assert [c.provenance for c in copy.cells] == [c.provenance for c in hand.cells]
    odd = replace(hand.cells[0], provenance={"a key": 'with "quotes" \\ and a slash', "n": 3})
    path.write_text(settings_toml(replace(hand, cells=(odd,))))
    assert load_settings(path).cells[0].provenance == odd.provenance


def _file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


CELL = """
[[cell]]
system = "pendulum"
noise = 1.0
policy = "open_loop"
horizon = 10
n_samples = 256
n_scenarios = 8
n_iterations = 4
first_iterations = 40
kappa = 1.0
sampling_variance = 4.0
gain_variance = 1.0
"""
HEAD = 'name = "mine"\nnoise_model = "clipped"\n'


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("name = ", "not valid TOML"),
        ('noise_model = "clipped"\n' + CELL, "needs a string 'name'"),
        (HEAD, r"needs at least one \[\[cell\]\] table"),
        (HEAD + "colour = 1\n" + CELL, r"unknown keys \['colour'\]"),
        (HEAD + CELL + "colour = 1\n", r"cell 1: unknown keys \['colour'\]"),
        (HEAD + CELL.replace("n_samples = 256", "n_samples = 0"), "cell 1 .*n_samples"),
        (HEAD + CELL.replace("horizon = 10", "horizon = 2.5"), "cell 1 .*horizon"),
        (HEAD + CELL.replace("kappa = 1.0", "kappa = -1.0"), "cell 1 .*kappa"),
        (HEAD + CELL.replace('"open_loop"', '"neural"'), "cell 1 .*policy"),
        (HEAD + CELL.replace('"pendulum"', '"acrobot"'), "cell 1 .*system"),
        (HEAD + CELL + "step_power = 2.0\n", "step_power must be 0"),
        (HEAD + CELL + "polyak_from = 1.0\n", "polyak_from"),
        (HEAD + CELL.replace("horizon = 10\n", ""), "cell 1 .*horizon"),
        (HEAD + CELL + CELL, r"more than one cell for \[\('pendulum', 1.0, 'open_loop'\)\]"),
        (HEAD.replace('"clipped"', '"after"') + CELL, "noise_model"),
    ],
)
def test_a_bad_settings_file_is_refused_with_the_place(
    tmp_path: Path, text: str, match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        load_settings(_file(tmp_path, text))


def test_unknown_settings_and_cells_are_named(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"neither packaged .*hand.* nor a file"):
        load_settings("hnad")
    only = load_settings(_file(tmp_path, HEAD + CELL))
    with pytest.raises(KeyError, match="no cell for cartpole with open_loop"):
        only.cell("cartpole", 1.0)
    assert only.setup("pendulum", 3.0).noise == 3.0


def test_the_tuned_settings_cover_every_cell_with_their_provenance() -> None:
    tuned = load_settings("tuned")
    assert tuned.noise_model == "unclipped"
    assert load_settings() is tuned  # the default
    for system, noise in [*SETTINGS, ("pendulum", 0.0), ("cartpole", 0.0)]:
        for policy in POLICIES if noise > 0 else ("open_loop",):
            cell = tuned.cell(system, noise, policy)
            assert (cell.system, cell.noise, cell.policy) == (system, noise, policy)
            provenance = cell.provenance
            assert provenance["study"].startswith(f"{system}-{noise}-{policy}-unclipped")
            assert provenance["trials"] >= provenance["complete"] >= 1
            assert provenance["tuning_seeds"].startswith("5000-")
            assert provenance["warm_step_ms"] <= provenance["budget_ms"]
            assert provenance["budget_ms"] == (50.0 if system == "pendulum" else 20.0)
            setup = tuned.setup(system, noise, policy)
            assert setup.noise_model == "unclipped"
            assert setup.horizon == cell.horizon
            assert setup.controller.n_samples == cell.n_samples


def test_the_tuned_table1_cells_were_shipped_by_the_rule() -> None:
    from rs3kit.experiments.tuning import RULE

    tuned = load_settings("tuned")
    for system, noise in SETTINGS:
        for policy in POLICIES:
            provenance = tuned.cell(system, noise, policy).provenance
            assert provenance["rule"] == RULE
            # the chosen candidate's CVaR lies inside the best one's interval, which
            # holds the best one's CVaR, and it is no slower than the best one
            low, high = provenance["best_interval_low"], provenance["best_interval_high"]
            assert low <= provenance["best_cvar"] <= provenance["objective_cvar"] <= high
            assert provenance["within_interval"] >= 1
            listed = dict(
                entry.split(" ", 1) for entry in str(provenance["candidates"]).split("; ")
            )
            best = listed[str(provenance["best"])]
            assert f"CVaR {provenance['best_cvar']:.2f}" in best
            best_ms = float(best.rsplit(", ", 1)[1].removesuffix(" ms"))
            assert provenance["warm_step_ms"] <= best_ms + 0.005  # listed to 0.01 ms
    # The main job's cell (`rs3kit run`'s default) steps within a quarter of the 50 ms.
    main_job = tuned.cell("pendulum", 1.0, "open_loop").provenance
    assert main_job["warm_step_ms"] <= 12.5
