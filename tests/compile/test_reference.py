"""Compiled rollouts of the built-in systems against independent numpy references.

Every reference here is written from the physics in the systems' docstrings
(and gymnasium's source for Pendulum-v1 and CartPole-v1): a plain loop over
the time steps, vectorised over candidates and scenarios, with its own
integrators (explicit Euler, semi-implicit Euler, classical RK4, the exact
zero-order-hold map of the double integrator), its own control clipping
``u_t = clip(u_planned_t + w_t, lower, upper)`` and its own quadratic cost
``J = sum_t e_t' Q e_t + u_t' R u_t + e_T' Qf e_T`` with the angle errors
wrapped as ``a - 2 pi floor((a + pi) / (2 pi))``. Nothing of rs3kit is called
to compute a reference: no ``model.step``, no ``symbolic_step``, no CasADi
function of the cost. The control bounds and nominal parameters are
restated from the docstrings too, and checked against the models' own.

The last tests step the real gymnasium environments through whole rollouts
with per-scenario parameters (tests/systems/test_gymnasium.py checks single
steps): Pendulum-v1's own reward gives the cost, with the environment's own
torque clip and speed clip; CartPole-v1 gives the states, with either of its
integrators.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium
import numpy as np
import pytest

from rs3kit.compile import build, compile_rollout
from rs3kit.costs import QuadraticCost
from rs3kit.systems import CartPole, DoubleIntegrator, Pendulum, Quadcopter

RTOL = 1e-9
ATOL = 1e-12
N, M = 3, 4


def _c_compiler_available() -> bool:
    try:
        build.compiler()
    except build.CompilerUnavailable:
        return False
    return True


BACKENDS = [
    pytest.param(
        "c", marks=pytest.mark.skipif(not _c_compiler_available(), reason="no C compiler")
    ),
    "numpy",
]


# --------------------------------------------------------------------------
# The physics, written from the docstrings. Every function takes arrays of
# states x (..., nx), controls u (..., nu) and parameters p (..., n_params)
# that broadcast against each other, and returns the accelerations of the
# velocity states, in their order.
# --------------------------------------------------------------------------


def pendulum_acceleration(x, u, p):
    """theta_ddot = 3 g / (2 l) sin(theta) + 3 / (m l^2) u, p = [g, m, l]."""
    g, m, length = p[..., 0], p[..., 1], p[..., 2]
    theta = x[..., 0]
    return (3.0 * g / (2.0 * length) * np.sin(theta) + 3.0 / (m * length**2) * u[..., 0])[..., None]


def cartpole_acceleration(x, u, p):
    """CartPole-v1's [x_ddot, theta_ddot], p = [gravity, masscart, masspole, half length]."""
    gravity, masscart, masspole, length = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    theta, theta_dot = x[..., 2], x[..., 3]
    total = masscart + masspole
    pml = masspole * length
    cos, sin = np.cos(theta), np.sin(theta)
    temp = (u[..., 0] + pml * theta_dot**2 * sin) / total
    theta_acc = (gravity * sin - cos * temp) / (length * (4.0 / 3.0 - masspole * cos**2 / total))
    x_acc = temp - pml * theta_acc * cos / total
    return np.stack([x_acc, theta_acc], axis=-1)


def quadcopter_acceleration(x, u, p):
    """Elkholy's quadcopter with linear drag, p = [mass, Ixx, Iyy, Izz, gravity, drag]."""
    mass, ixx, iyy, izz, gravity, drag = (p[..., i] for i in range(6))
    phi, theta, psi = x[..., 3], x[..., 4], x[..., 5]
    vx, vy, vz, wp, wq, wr = (x[..., i] for i in range(6, 12))
    u1, u2, u3, u4 = (u[..., i] for i in range(4))
    rotation_x = np.cos(phi) * np.sin(theta) * np.cos(psi) + np.sin(phi) * np.sin(psi)
    rotation_y = np.cos(phi) * np.sin(theta) * np.sin(psi) - np.sin(phi) * np.cos(psi)
    rotation_z = np.cos(phi) * np.cos(theta)
    return np.stack(
        [
            rotation_x * u1 / mass - drag * vx / mass,
            rotation_y * u1 / mass - drag * vy / mass,
            rotation_z * u1 / mass - gravity - drag * vz / mass,
            wq * wr * (iyy - izz) / ixx + u2 / ixx,
            wp * wr * (izz - ixx) / iyy + u3 / iyy,
            wp * wq * (ixx - iyy) / izz + u4 / izz,
        ],
        axis=-1,
    )


@dataclass(frozen=True)
class Mechanics:
    """A second-order system: positions' rates are the velocities."""

    positions: tuple[int, ...]
    velocities: tuple[int, ...]
    acceleration: Callable

    def rates(self, x, u, p):
        rate = np.empty_like(x)
        rate[..., self.positions] = x[..., self.velocities]
        rate[..., self.velocities] = self.acceleration(x, u, p)
        return rate


def euler(mechanics, x, u, p, h):
    return x + h * mechanics.rates(x, u, p)


def rk4(mechanics, x, u, p, h):
    k1 = mechanics.rates(x, u, p)
    k2 = mechanics.rates(x + 0.5 * h * k1, u, p)
    k3 = mechanics.rates(x + 0.5 * h * k2, u, p)
    k4 = mechanics.rates(x + h * k3, u, p)
    return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def semi_implicit_euler(mechanics, x, u, p, h):
    """Velocities first, then the positions with the new velocities."""
    new = x.copy()
    new[..., mechanics.velocities] = x[..., mechanics.velocities] + h * mechanics.acceleration(
        x, u, p
    )
    new[..., mechanics.positions] = x[..., mechanics.positions] + h * new[..., mechanics.velocities]
    return new


def integrated(mechanics, integrator, dt, substeps=1):
    """The step map of ``substeps`` integrator steps of ``dt / substeps``."""
    h = dt / substeps

    def step(x, u, p):
        for _ in range(substeps):
            x = integrator(mechanics, x, u, p, h)
        return x

    return step


PENDULUM = Mechanics((0,), (1,), pendulum_acceleration)
CARTPOLE = Mechanics((0, 2), (1, 3), cartpole_acceleration)
QUADCOPTER = Mechanics(tuple(range(6)), tuple(range(6, 12)), quadcopter_acceleration)


def gym_pendulum_step(dt, max_speed):
    """Pendulum-v1: the new speed clipped, then the angle with the new speed."""

    def step(x, u, p):
        speed = np.clip(
            x[..., 1] + pendulum_acceleration(x, u, p)[..., 0] * dt, -max_speed, max_speed
        )
        return np.stack([x[..., 0] + speed * dt, speed], axis=-1)

    return step


def double_integrator_step(dim, dt):
    """The exact zero-order-hold map: q' = q + dt v + dt^2 u / 2m, v' = v + dt u / m."""

    def step(x, u, p):
        mass = p[..., :1]
        q, v = x[..., :dim], x[..., dim:]
        return np.concatenate([q + dt * v + 0.5 * dt**2 * u / mass, v + dt * u / mass], axis=-1)

    return step


# --------------------------------------------------------------------------
# The cost and the rollout.
# --------------------------------------------------------------------------


def wrap(angle):
    return angle - 2.0 * np.pi * np.floor((angle + np.pi) / (2.0 * np.pi))


@dataclass(frozen=True)
class Weights:
    """The numbers of a quadratic cost: both the reference and QuadraticCost are made of them."""

    Q: np.ndarray
    R: np.ndarray
    Qf: np.ndarray
    target: np.ndarray
    angles: tuple[int, ...]

    def cost(self) -> QuadraticCost:
        return QuadraticCost(self.Q, self.R, self.target, Qf=self.Qf, angles=self.angles)

    def errors(self, states):
        error = states - self.target
        for i in self.angles:
            error[..., i] = wrap(error[..., i])
        return error

    def total(self, states, applied):
        """J = sum_t e_t' Q e_t + u_t' R u_t + e_T' Qf e_T over (N, M, T + 1, nx) states."""
        error = self.errors(states)
        stage, final = error[..., :-1, :], error[..., -1, :]
        running = np.einsum("...i,ij,...j->...", stage, self.Q, stage)
        running += np.einsum("...i,ij,...j->...", applied, self.R, applied)
        return running.sum(axis=-1) + np.einsum("...i,ij,...j->...", final, self.Qf, final)


def _matrix(w):
    """A weight matrix from diagonal weights or a full matrix."""
    w = np.asarray(w, dtype=float)
    return np.diag(w) if w.ndim == 1 else w


def weights(q, r, target, *, qf=None, angles=()):
    qf = q if qf is None else qf
    return Weights(_matrix(q), _matrix(r), _matrix(qf), np.asarray(target, float), tuple(angles))


def reference_rollout(step, lower, upper, x0, params, controls, noise):
    """States (N, M, T + 1, nx) and applied controls (N, M, T, nu), step by step."""
    n, horizon, nu = controls.shape
    m = x0.shape[0]
    if noise is None:
        noise = np.zeros((m, horizon, nu))
    if noise.ndim == 3:
        noise = np.broadcast_to(noise, (n, m, horizon, nu))
    x = np.broadcast_to(x0, (n, m, x0.shape[1])).copy()
    p = params[None]  # (1, M, n_params): each scenario its own parameters
    states, applied = [x], []
    for t in range(horizon):
        u = np.clip(controls[:, None, t, :] + noise[:, :, t, :], lower, upper)
        x = step(x, u, p)
        states.append(x)
        applied.append(u)
    return np.stack(states, axis=2), np.stack(applied, axis=2)


# --------------------------------------------------------------------------
# The cases.
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    model: object
    step: Callable
    weights: Weights
    lower: np.ndarray  # the bounds as the docstrings state them
    upper: np.ndarray
    nominal: np.ndarray  # the nominal parameters as the docstrings state them
    x0_scale: np.ndarray
    control_low: np.ndarray  # planned controls are drawn from [low, high], beyond the bounds
    control_high: np.ndarray
    noise_std: np.ndarray
    horizon: int
    spread: float = 0.3  # parameters per scenario in nominal * [1 - spread, 1 + spread]


def _pendulum_case(model, step, lower, upper, nominal, horizon, target=(0.4, 0.0)):
    return Case(
        model,
        step,
        weights([3.0, 0.01], [0.01], target, qf=[10.0, 0.2], angles=(0,)),
        np.array([lower]),
        np.array([upper]),
        np.array(nominal),
        np.array([4.0, 6.0]),  # angles beyond +-pi: the wrap is exercised
        np.array([1.5 * lower]),
        np.array([1.5 * upper]),
        np.array([0.3 * upper]),
        horizon,
    )


def _cartpole_case(model, step, horizon):
    return Case(
        model,
        step,
        weights([0.5, 0.1, 2.0, 0.1], [0.001], [0.2, 0.0, 0.0, 0.0], qf=[5, 1, 20, 1], angles=(2,)),
        np.array([-15.0]),
        np.array([15.0]),
        np.array([9.8, 1.0, 0.1, 0.5]),
        np.array([1.0, 1.0, 3.5, 2.0]),
        np.array([-25.0]),
        np.array([25.0]),
        np.array([5.0]),
        horizon,
    )


_MASS, _IXX, _IZZ, _G = 0.468, 4.856e-3, 8.801e-3, 9.81
_QUAD_NOMINAL = np.array([_MASS, _IXX, _IXX, _IZZ, _G, 0.1])
_QUAD_WEIGHTS = weights(
    np.r_[np.ones(6), 0.1 * np.ones(6)],
    [0.01, 1.0, 1.0, 1.0],
    [1.0, -0.5, 2.0, 0.1, -0.1, 0.3] + [0.0] * 6,
    qf=np.r_[10 * np.ones(6), np.ones(6)],
    angles=(3, 4, 5),
)

_rng = np.random.default_rng(42)
_DI_Q = (lambda a: a @ a.T)(_rng.normal(size=(4, 4)))  # a full PSD matrix: the cross terms count
_DI_R = np.array([[0.2, 0.05], [0.05, 0.1]])

CASES = {
    "pendulum-semi-implicit": _pendulum_case(
        Pendulum(),
        integrated(PENDULUM, semi_implicit_euler, 0.05),
        -10.0,
        10.0,
        [10.0, 1.0, 1.0],
        20,
    ),
    "pendulum-rk4-substeps": _pendulum_case(
        Pendulum(integrator="rk4", substeps=2),
        integrated(PENDULUM, rk4, 0.05, substeps=2),
        -10.0,
        10.0,
        [10.0, 1.0, 1.0],
        15,
    ),
    "pendulum-euler-custom": _pendulum_case(
        Pendulum(g=9.81, m=0.7, l=1.3, dt=0.04, max_torque=3.0, integrator="euler", substeps=3),
        integrated(PENDULUM, euler, 0.04, substeps=3),
        -3.0,
        3.0,
        [9.81, 0.7, 1.3],
        12,
        target=(-2.5, 0.5),
    ),
    "pendulum-gym": _pendulum_case(
        Pendulum.gym(), gym_pendulum_step(0.05, 8.0), -2.0, 2.0, [10.0, 1.0, 1.0], 20
    ),
    "cartpole-euler": _cartpole_case(CartPole(), integrated(CARTPOLE, euler, 0.02), 20),
    "cartpole-semi-implicit": _cartpole_case(
        CartPole(integrator="semi_implicit_euler"),
        integrated(CARTPOLE, semi_implicit_euler, 0.02),
        17,
    ),
    "cartpole-rk4-substeps": _cartpole_case(
        CartPole(integrator="rk4", substeps=3), integrated(CARTPOLE, rk4, 0.02, substeps=3), 9
    ),
    # Torques of up to 10 N m spin it beyond float range within the horizon:
    # the default bounds are checked with the thrust clipped at 0 and 20 and
    # small torques; tighter torque bounds check the torque clipping.
    "quadcopter-rk4": Case(
        Quadcopter(),
        integrated(QUADCOPTER, rk4, 0.05),
        _QUAD_WEIGHTS,
        np.array([0.0, -10.0, -10.0, -1.0]),
        np.array([20.0, 10.0, 10.0, 1.0]),
        _QUAD_NOMINAL,
        np.r_[np.ones(3), 0.3 * np.ones(3), np.ones(3), 0.5 * np.ones(3)],
        np.array([-4.0, -0.01, -0.01, -0.001]),
        np.array([24.0, 0.01, 0.01, 0.001]),
        np.array([2.0, 0.002, 0.002, 0.0002]),
        10,
    ),
    "quadcopter-tight-bounds-substeps": Case(
        Quadcopter(
            control_lower=(1.0, -0.01, -0.02, -0.001),
            control_upper=(8.0, 0.01, 0.02, 0.003),
            dt=0.03,
            substeps=2,
        ),
        integrated(QUADCOPTER, rk4, 0.03, substeps=2),
        _QUAD_WEIGHTS,
        np.array([1.0, -0.01, -0.02, -0.001]),
        np.array([8.0, 0.01, 0.02, 0.003]),
        _QUAD_NOMINAL,
        np.r_[np.ones(3), 0.3 * np.ones(3), np.ones(3), 0.5 * np.ones(3)],
        np.array([-2.0, -0.03, -0.05, -0.004]),
        np.array([11.0, 0.03, 0.05, 0.006]),
        np.array([1.0, 0.005, 0.005, 0.001]),
        14,
    ),
    "double-integrator": Case(
        DoubleIntegrator(dim=2, mass=2.0, dt=0.2, max_force=1.0),
        double_integrator_step(2, 0.2),
        weights(_DI_Q, _DI_R, [1.0, -1.0, 0.0, 0.5], qf=10 * np.eye(4)),
        np.array([-1.0, -1.0]),
        np.array([1.0, 1.0]),
        np.array([2.0]),
        np.ones(4),
        np.array([-2.0, -2.0]),
        np.array([2.0, 2.0]),
        np.array([0.5, 0.5]),
        7,
        spread=0.5,
    ),
}


def _inputs(case, rng, noise_shape):
    model = case.model
    horizon = case.horizon
    x0 = rng.uniform(-1.0, 1.0, (M, model.nx)) * case.x0_scale
    if case.weights.angles:  # two scenarios start with an angle error beyond +-pi
        angle = case.weights.angles[-1]
        x0[:2, angle] = case.weights.target[angle] + np.array([3.5, -3.7])
    params = case.nominal * rng.uniform(1 - case.spread, 1 + case.spread, (M, model.n_params))
    controls = rng.uniform(case.control_low, case.control_high, (N, horizon, model.nu))
    noise = None
    if noise_shape == "shared":
        noise = case.noise_std * rng.normal(size=(M, horizon, model.nu))
    elif noise_shape == "per-candidate":
        noise = case.noise_std * rng.normal(size=(N, M, horizon, model.nu))
    return x0, params, controls, noise


def _assert_close(actual, expected, what):
    """1e-9 relative, entry by entry (and 1e-12 of the largest entry absolute, for zeros)."""
    atol = ATOL * np.abs(expected).max()
    np.testing.assert_allclose(actual, expected, rtol=RTOL, atol=atol, err_msg=what)


def test_the_cases_state_the_models_settings() -> None:
    # The reference restates the bounds and nominal parameters from the
    # docstrings; here they are checked against the objects, so that a
    # wrong default shows as a failure, not as a reference that follows it.
    for name, case in CASES.items():
        np.testing.assert_array_equal(case.model.control_lower, case.lower, err_msg=name)
        np.testing.assert_array_equal(case.model.control_upper, case.upper, err_msg=name)
        np.testing.assert_array_equal(case.model.nominal_parameters, case.nominal, err_msg=name)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("noise_shape", ["shared", "per-candidate", "none"])
@pytest.mark.parametrize("name", CASES)
def test_rollout_matches_the_reference(name: str, noise_shape: str, backend: str) -> None:
    case = CASES[name]
    rng = np.random.default_rng(sum(map(ord, name + noise_shape)))
    x0, params, controls, noise = _inputs(case, rng, noise_shape)
    rollout = compile_rollout(case.model, case.weights.cost(), case.horizon, backend=backend)

    states, applied = reference_rollout(
        case.step, case.lower, case.upper, x0, params, controls, noise
    )
    costs = case.weights.total(states, applied)
    assert np.isfinite(costs).all()

    result = rollout.trajectories(x0, params, controls, noise)
    assert result.states.shape == (N, M, case.horizon + 1, case.model.nx)
    assert result.controls.shape == (N, M, case.horizon, case.model.nu)
    _assert_close(result.controls, applied, "applied controls")
    _assert_close(result.states, states, "states")
    np.testing.assert_allclose(result.costs, costs, rtol=RTOL, err_msg="trajectory costs")
    np.testing.assert_allclose(
        rollout(x0, params, controls, noise), costs, rtol=RTOL, err_msg="costs"
    )

    # The inputs exercise what they are meant to: both bounds clip ...
    assert (applied == case.lower).any()
    assert (applied == case.upper).any()
    # ... the angle errors leave [-pi, pi) and are wrapped back ...
    angles = list(case.weights.angles)
    if angles:
        raw = states[..., angles] - case.weights.target[angles]
        assert (np.abs(raw) > np.pi).any()
    # ... and each scenario's own parameters matter: the nominal ones, or the
    # unclipped controls, give costs far outside the tolerance.
    nominal = np.broadcast_to(case.nominal, params.shape)
    states_nominal, applied_nominal = reference_rollout(
        case.step, case.lower, case.upper, x0, nominal, controls, noise
    )
    assert np.abs(case.weights.total(states_nominal, applied_nominal) / costs - 1).max() > 1e-4
    states_raw, applied_raw = reference_rollout(
        case.step, -np.inf, np.inf, x0, params, controls, noise
    )
    with np.errstate(all="ignore"):
        unclipped = case.weights.total(states_raw, applied_raw)
    assert not np.allclose(unclipped, costs, rtol=1e-4)


# --------------------------------------------------------------------------
# Whole rollouts of the real gymnasium environments.
# --------------------------------------------------------------------------


def test_pendulum_gym_rollout_costs_are_pendulum_v1_negative_returns() -> None:
    # Q = diag(1, 0.1), R = 0.001 and no terminal cost is Pendulum-v1's
    # reward, -(angle_normalize(th)^2 + 0.1 thdot^2 + 0.001 u^2), on the
    # state before the step and the torque the environment clipped itself.
    horizon = 20
    model = Pendulum.gym()
    cost = QuadraticCost([1.0, 0.1], [0.001], [0.0, 0.0], Qf=[0.0, 0.0], angles=(0,))
    rng = np.random.default_rng(3)
    x0 = np.column_stack([rng.uniform(-np.pi, np.pi, M), rng.uniform(-8, 8, M)])
    x0[:2] = [[1.0, 7.9], [-1.0, -7.9]]  # spinning near the speed clip, both ways
    params = np.array([10.0, 1.0, 1.0]) * rng.uniform(0.7, 1.3, (M, 3))
    controls = rng.uniform(-3.0, 3.0, (N, horizon, 1))
    noise = 0.8 * rng.normal(size=(N, M, horizon, 1))
    result = compile_rollout(model, cost, horizon).trajectories(x0, params, controls, noise)

    env = gymnasium.make("Pendulum-v1").unwrapped
    env.reset(seed=0)
    returns = np.zeros((N, M))
    states = np.zeros((N, M, horizon + 1, 2))
    clipped_speeds = set()
    for i in range(N):
        for j in range(M):
            env.g, env.m, env.l = params[j]
            env.state = x0[j].copy()
            states[i, j, 0] = env.state
            for t in range(horizon):
                # The environment clips the torque to its max_torque = 2.
                _, reward, *_ = env.step(controls[i, t] + noise[i, j, t])
                returns[i, j] += reward
                states[i, j, t + 1] = env.state
                if abs(env.state[1]) == env.max_speed:
                    clipped_speeds.add(env.state[1])
    assert clipped_speeds == {-8.0, 8.0}  # the environment's speed clip, both ways
    assert (np.abs(result.controls) == 2.0).any()
    np.testing.assert_allclose(result.states, states, rtol=RTOL, atol=1e-12)
    np.testing.assert_allclose(result.costs, -returns, rtol=RTOL)


@pytest.mark.parametrize("integrator", ["euler", "semi_implicit_euler"])
def test_cartpole_gym_rollout_follows_cartpole_v1(integrator: str) -> None:
    # CartPole-v1 pushes with +-force_mag: each step sets force_mag to the
    # applied force's magnitude, and the pole's parameters per scenario.
    horizon = 15
    model = CartPole(max_force=10.0, integrator=integrator)
    w = CASES["cartpole-euler"].weights
    cost = w.cost()
    rng = np.random.default_rng(4)
    x0 = rng.uniform(-1.0, 1.0, (M, 4)) * [1.0, 1.0, 0.3, 1.0]
    params = np.array([9.8, 1.0, 0.1, 0.5]) * rng.uniform(0.7, 1.3, (M, 4))
    controls = rng.uniform(-15.0, 15.0, (N, horizon, 1))
    noise = 3.0 * rng.normal(size=(M, horizon, 1))
    result = compile_rollout(model, cost, horizon).trajectories(x0, params, controls, noise)

    env = gymnasium.make("CartPole-v1").unwrapped
    env.kinematics_integrator = "euler" if integrator == "euler" else "semi-implicit"
    env.reset(seed=0)
    states = np.zeros((N, M, horizon + 1, 4))
    forces = np.zeros((N, M, horizon, 1))
    for i in range(N):
        for j in range(M):
            env.gravity, env.masscart, env.masspole, env.length = params[j]
            env.total_mass = env.masspole + env.masscart
            env.polemass_length = env.masspole * env.length
            env.state = x0[j].copy()
            states[i, j, 0] = env.state
            for t in range(horizon):
                force = float(np.clip(controls[i, t, 0] + noise[j, t, 0], -10.0, 10.0))
                forces[i, j, t] = force
                env.force_mag = abs(force)
                env.steps_beyond_terminated = None
                env.step(int(force > 0))
                states[i, j, t + 1] = env.state
    assert (np.abs(forces) == 10.0).any()
    np.testing.assert_allclose(result.controls, forces, rtol=RTOL, atol=0)
    np.testing.assert_allclose(result.states, states, rtol=RTOL, atol=1e-12)
    np.testing.assert_allclose(result.costs, w.total(states, forces), rtol=RTOL)
