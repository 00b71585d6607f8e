"""The noise-free optimum of the paper's pendulum task by a direct NLP solve (CasADi + IPOPT).

No controller can beat it without noise; it says how far from optimal the
controller is. The issue's calibration: 168.09 for episodes beyond about 60
steps.
"""

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from rs3kit.experiments import (
    cartpole_setup,
    load_settings,
    make_controller,
    pendulum_setup,
    run_episode,
)
from rs3kit.mpc import RS3Config
from rs3kit.sim import Trajectory
from rs3kit.systems import CartPole, Pendulum


def _controller_episode(steps: int) -> Trajectory:
    setup = replace(
        pendulum_setup(noise=0.0, settings="hand"),
        steps=steps,
        horizon=30,
        controller=RS3Config(n_samples=512, n_scenarios=1, n_iterations=4, first_iterations=40),
    )
    return run_episode(setup, make_controller(setup), 1000)


def noise_free_optimum(guess: Trajectory) -> float:
    """min sum_{k<K} l(x_k, u_k) + l(x_K) from [-pi, 0], |u| <= 10, warm-started at ``guess``."""
    states, controls = guess.states.copy(), guess.controls.copy()
    if states[-1, 0] < -np.pi:  # it swung the other way: mirror it (the task is symmetric)
        states, controls = np.column_stack([-2 * np.pi - states[:, 0], -states[:, 1]]), -controls
    steps = controls.shape[0]
    model = Pendulum()
    # The raw discrete map: |u| <= 10 is a constraint, so no clip is needed.
    xs, us, ps = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 3)
    step = ca.Function("step", [xs, us, ps], [model.symbolic_step(xs, us, ps)])
    p = ca.DM(model.nominal_parameters)
    opti = ca.Opti()
    x = opti.variable(2, steps + 1)
    u = opti.variable(1, steps)
    opti.subject_to(x[:, 0] == ca.DM([-np.pi, 0.0]))
    cost = 0
    for k in range(steps):
        opti.subject_to(x[:, k + 1] == step(x[:, k], u[:, k], p))
        # Swinging up through increasing theta keeps theta in [-pi, 0]: no wrap.
        cost += 3.0 * x[0, k] ** 2 + 0.01 * x[1, k] ** 2 + 0.01 * u[0, k] ** 2
    cost += 3.0 * x[0, steps] ** 2 + 0.01 * x[1, steps] ** 2
    opti.subject_to(opti.bounded(-10.0, u, 10.0))
    opti.set_initial(x, states.T)
    opti.set_initial(u, controls.T)
    opti.minimize(cost)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    return float(opti.solve().value(cost))


@pytest.mark.parametrize("steps", [80, 100])
def test_the_noise_free_optimum_and_the_controller_gap(steps: int) -> None:
    episode = _controller_episode(steps)
    optimum = noise_free_optimum(episode)
    assert optimum == pytest.approx(168.09, abs=0.01)  # the calibration
    # No controller beats it; this RS3 budget (N = 512, K = 4, horizon 30)
    # lands 1.6-1.8 % above it (measured), within 2 %.
    assert episode.total_cost >= optimum - 1e-6
    assert episode.total_cost <= 1.02 * optimum


def cartpole_optimum(guess: Trajectory) -> float:
    """The same for the cart-pole: from [0, 0, -pi, 0], |u| <= 15, 150 steps."""
    states, controls = guess.states.copy(), guess.controls.copy()
    if states[-1, 2] < -np.pi:  # swung the other way: mirror (x, v, theta, omega, u)
        states = np.column_stack(
            [-states[:, 0], -states[:, 1], -2 * np.pi - states[:, 2], -states[:, 3]]
        )
        controls = -controls
    steps = controls.shape[0]
    model = CartPole()
    xs, us, ps = ca.SX.sym("x", 4), ca.SX.sym("u", 1), ca.SX.sym("p", model.n_params)
    step = ca.Function("step", [xs, us, ps], [model.symbolic_step(xs, us, ps)])
    p = ca.DM(model.nominal_parameters)
    q = ca.DM([0.01, 0.1, 1.0, 0.1])
    opti = ca.Opti()
    x = opti.variable(4, steps + 1)
    u = opti.variable(1, steps)
    opti.subject_to(x[:, 0] == ca.DM([0.0, 0.0, -np.pi, 0.0]))
    cost = 0
    for k in range(steps):
        opti.subject_to(x[:, k + 1] == step(x[:, k], u[:, k], p))
        cost += ca.dot(q, x[:, k] ** 2) + 0.001 * u[0, k] ** 2
    cost += ca.dot(q, x[:, steps] ** 2)
    opti.subject_to(opti.bounded(-15.0, u, 15.0))
    opti.set_initial(x, states.T)
    opti.set_initial(u, controls.T)
    opti.minimize(cost)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    return float(opti.solve().value(cost))


def test_the_cartpole_noise_free_optimum_and_the_controller_gap() -> None:
    setup = cartpole_setup(noise=0.0, settings="hand")
    episode = run_episode(setup, make_controller(setup), 1000)
    optimum = cartpole_optimum(episode)
    assert optimum == pytest.approx(289.73, abs=0.01)  # the calibration
    assert episode.total_cost >= optimum - 1e-6
    # The Table 1 setting (horizon 40, N = 256, M = 8, K = 4) lands 2.5 %
    # above it without noise (296.9, measured); within 5 %.
    assert episode.total_cost <= 1.05 * optimum


@pytest.mark.parametrize(("system", "optimum"), [("pendulum", 168.085), ("cartpole", 289.733)])
def test_the_tuned_noise_free_controllers_are_within_half_a_percent(
    system: str, optimum: float
) -> None:
    # The IPOPT optima above (checked by the two tests before this one); the
    # issue's target is 0.5 %: 168.93 and 291.18. Measured on seeds 1000-1019:
    # 168.09 on every pendulum seed, 289.81-289.96 for the cart-pole.
    setup = (pendulum_setup if system == "pendulum" else cartpole_setup)(noise=0.0)
    assert load_settings().cell(system, 0.0).noise == 0.0  # its own tuned cell
    for seed in (1000, 1001):
        episode = run_episode(setup, make_controller(setup), seed)
        assert optimum - 1e-3 <= episode.total_cost <= 1.005 * optimum
