"""The figures are written (off-screen) and show what they say.

Each plotting function's Figure is captured as it is saved (``Figure.savefig``
wrapped to record ``self``), and its artists are compared with the data the
test gave it: the lines' data against the states and controls over ``k dt``,
the histogram bars against counts made here from the costs, the marked mean,
VaR and CVaR against the estimators written here (the Kolla VaR
``inf{x : F(x) >= gamma}`` by sorting, CVaR ``= VaR + mean((J - VaR)^+) /
(1 - gamma)``), and, where the function draws its own samples, against the
distributions' closed forms and against the plotted histogram itself.
"""

import math

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.patches import Rectangle
from scipy import optimize, stats

from rs3kit.plotting import (
    plot_belief,
    plot_cost_histogram,
    plot_risk_measures,
    plot_trajectories,
)
from rs3kit.sim import Trajectory

PNG = b"\x89PNG\r\n\x1a\n"




def _only_figure(saved):
    assert len(saved) == 1
    return saved.pop()


def _assert_png(path):
    assert path.read_bytes()[:8] == PNG
    assert path.stat().st_size > 5000


def _trajectory(rng, steps, nx, nu, **extra):
    return Trajectory(
        states=rng.normal(size=(steps + 1, nx)),
        controls=rng.normal(size=(steps, nu)),
        running_costs=np.ones(steps),
        terminal_cost=1.0,
        total_cost=steps + 1.0,
        solve_times=np.zeros(steps),
        **extra,
    )


# --------------------------------------------------------------------------
# Independent estimators.
# --------------------------------------------------------------------------


def kolla_var(costs, gamma):
    """inf{x : F(x) >= gamma} of the empirical distribution, by sorting."""
    ordered = np.sort(costs)
    n = ordered.size
    # F(ordered[k]) >= (k + 1) / n; the division rounds (k + 1) / n and the
    # decimal gamma to the same double when they are equal.
    k = next(k for k in range(n) if (k + 1) / n >= gamma)
    return ordered[k]


def kolla_cvar(costs, gamma):
    var = kolla_var(costs, gamma)
    with np.errstate(invalid="ignore"):
        return var + np.mean(np.maximum(costs - var, 0.0)) / (1.0 - gamma)


def scott_kde(samples, grid):
    """A Gaussian kernel density with Scott's bandwidth n^(-1/5) times the sample std."""
    bandwidth = samples.size ** (-1 / 5) * samples.std(ddof=1)
    z = (grid[:, None] - samples[None, :]) / bandwidth
    return np.exp(-0.5 * z**2).sum(axis=1) / (samples.size * bandwidth * math.sqrt(2 * math.pi))


# --------------------------------------------------------------------------
# Reading a figure.
# --------------------------------------------------------------------------


def _bars(axis):
    """Left edges, widths and heights of the histogram's bars."""
    bars = [patch for patch in axis.patches if isinstance(patch, Rectangle)]
    left = np.array([bar.get_x() for bar in bars])
    width = np.array([bar.get_width() for bar in bars])
    height = np.array([bar.get_height() for bar in bars])
    return left, width, height


def _counts(axis, total):
    """The sample counts of a density histogram of ``total`` samples."""
    left, width, height = _bars(axis)
    counts = height * width * total
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    return left, width, np.round(counts).astype(int)


def _marks(axis):
    """Labelled vertical lines: {label: x}."""
    marks = {}
    for line in axis.get_lines():
        x = np.asarray(line.get_xdata(), dtype=float)
        if line.get_label().startswith("_") or x.size != 2 or x[0] != x[1]:
            continue
        np.testing.assert_array_equal(line.get_ydata(), [0, 1])  # spans the axis
        marks[line.get_label()] = x[0]
    return marks


def _legend(axis):
    return [text.get_text() for text in axis.get_legend().get_texts()]


# --------------------------------------------------------------------------
# plot_trajectories
# --------------------------------------------------------------------------


def test_trajectories_show_every_state_and_control_over_time(tmp_path, saved) -> None:
    rng = np.random.default_rng(0)
    steps, dt = 10, 0.1
    trajectories = [_trajectory(rng, steps, 2, 1) for _ in range(3)]
    path = plot_trajectories(
        trajectories, tmp_path / "t.png", state_names=("a", "b"), control_names=("u",), dt=dt
    )
    assert path == tmp_path / "t.png"
    _assert_png(path)
    figure = _only_figure(saved)

    axes = figure.get_axes()
    assert [axis.get_ylabel() for axis in axes] == ["a", "b", "u"]
    assert axes[-1].get_xlabel() == "time [s]"
    time = np.array([k * dt for k in range(steps + 1)])
    for i in range(2):  # one line per trajectory: the state against k dt
        lines = axes[i].get_lines()
        assert len(lines) == len(trajectories)
        for line, trajectory in zip(lines, trajectories, strict=True):
            np.testing.assert_allclose(
                line.get_xydata(), np.column_stack([time, trajectory.states[:, i]]), rtol=1e-15
            )
    lines = axes[2].get_lines()
    assert len(lines) == len(trajectories)
    for line, trajectory in zip(lines, trajectories, strict=True):
        # u_k is held over [k dt, (k+1) dt): a post step from each k dt, the
        # last one drawn to the end of the episode.
        assert line.get_drawstyle() == "steps-post"
        held = np.append(trajectory.controls[:, 0], trajectory.controls[-1, 0])
        np.testing.assert_allclose(line.get_xydata(), np.column_stack([time, held]), rtol=1e-15)


def test_one_signal_gets_one_panel(tmp_path, saved) -> None:
    rng = np.random.default_rng(1)
    trajectory = _trajectory(rng, 5, 1, 1)
    plot_trajectories(
        [trajectory], tmp_path / "one.png", state_names=(), control_names=("u",), dt=1
    )
    (axis,) = _only_figure(saved).get_axes()
    assert axis.get_ylabel() == "u"
    held = np.append(trajectory.controls[:, 0], trajectory.controls[-1, 0])
    np.testing.assert_array_equal(
        axis.get_lines()[0].get_xydata(), np.column_stack([np.arange(6), held])
    )


# --------------------------------------------------------------------------
# plot_belief
# --------------------------------------------------------------------------


def test_belief_shows_mean_band_and_truth(tmp_path, saved) -> None:
    rng = np.random.default_rng(2)
    steps, dt, nx = 8, 0.05, 2
    mean = rng.normal(size=(steps + 1, 3))
    std = rng.uniform(0.1, 0.5, size=(steps + 1, 3))
    trajectory = _trajectory(rng, steps, nx, 1, belief_mean=mean, belief_std=std)
    names = ("theta", "omega", "mass")
    path = plot_belief(trajectory, tmp_path / "b.png", names=names, dt=dt, true_parameters=[0.7])
    _assert_png(path)
    axes = _only_figure(saved).get_axes()
    assert [axis.get_ylabel() for axis in axes] == list(names)
    assert axes[-1].get_xlabel() == "time [s]"
    assert _legend(axes[0]) == ["posterior mean", "truth"]
    time = np.array([k * dt for k in range(steps + 1)])
    for i, axis in enumerate(axes):
        estimate, truth = axis.get_lines()
        assert estimate.get_linestyle() == ":"
        np.testing.assert_allclose(estimate.get_xydata(), np.column_stack([time, mean[:, i]]))
        if i < nx:  # the true state over time
            np.testing.assert_allclose(
                truth.get_xydata(), np.column_stack([time, trajectory.states[:, i]])
            )
        else:  # the true parameter as a horizontal line
            np.testing.assert_array_equal(truth.get_ydata(), [0.7, 0.7])
        # The band's outline runs along mean - 3 std and mean + 3 std.
        (band,) = [c for c in axis.collections if isinstance(c, PolyCollection)]
        vertices = band.get_paths()[0].vertices
        for k, t in enumerate(time):
            at_t = vertices[np.isclose(vertices[:, 0], t, rtol=0, atol=1e-12), 1]
            assert at_t.min() == pytest.approx(mean[k, i] - 3 * std[k, i], rel=1e-12)
            assert at_t.max() == pytest.approx(mean[k, i] + 3 * std[k, i], rel=1e-12)


def test_belief_needs_a_belief_and_one_name_per_entry(tmp_path) -> None:
    rng = np.random.default_rng(3)
    with pytest.raises(ValueError, match="no belief"):
        plot_belief(_trajectory(rng, 3, 2, 1), tmp_path / "x.png", names=("a", "b"), dt=0.1)
    trajectory = _trajectory(rng, 3, 2, 1, belief_mean=np.zeros((4, 2)), belief_std=np.ones((4, 2)))
    with pytest.raises(ValueError, match="names"):
        plot_belief(trajectory, tmp_path / "x.png", names=("a",), dt=0.1)


# --------------------------------------------------------------------------
# plot_cost_histogram
# --------------------------------------------------------------------------


@pytest.mark.parametrize("gamma", [0.9, 0.75])
def test_cost_histogram_shows_the_costs_and_their_risk(tmp_path, saved, gamma) -> None:
    costs = np.random.default_rng(4).gamma(2.0, size=40)
    path = plot_cost_histogram(costs, tmp_path / "h.png", gamma=gamma)
    _assert_png(path)
    (axis,) = _only_figure(saved).get_axes()
    assert axis.get_xlabel() == "episode cost"
    assert axis.get_ylabel() == "density"

    # 20 bars from the smallest to the largest cost, holding every cost.
    left, width, counts = _counts(axis, costs.size)
    assert counts.size == 20
    assert left[0] == pytest.approx(costs.min(), rel=1e-12)
    assert left[-1] + width[-1] == pytest.approx(costs.max(), rel=1e-12)
    right = left + width
    inside = (costs[None, :] >= left[:, None]) & (costs[None, :] < right[:, None])
    inside[-1] |= costs == costs.max()
    np.testing.assert_array_equal(counts, inside.sum(axis=1))
    assert counts.sum() == costs.size

    # The kernel density over the costs' range.
    (density,) = [line for line in axis.get_lines() if line.get_label().startswith("_")]
    grid, values = density.get_xydata().T
    np.testing.assert_allclose(grid, np.linspace(costs.min(), costs.max(), 200), rtol=1e-12)
    np.testing.assert_allclose(values, scott_kde(costs, grid), rtol=1e-9)

    expected = {
        "mean": costs.sum() / costs.size,
        f"VaR {gamma}": kolla_var(costs, gamma),
        f"CVaR {gamma}": kolla_cvar(costs, gamma),
    }
    assert expected[f"CVaR {gamma}"] > expected[f"VaR {gamma}"] > expected["mean"]
    legend = [f"{name} = {value:.1f}" for name, value in expected.items()]
    tail = f"{(1 - gamma) * costs.size:.6g}"  # 4 of 40, 10 of 40
    assert _legend(axis) == [*legend, f"CVaR {gamma}: the mean of\nthe worst {tail} of 40 episodes"]
    marks = _marks(axis)
    assert list(marks) == legend
    for (name, value), label in zip(expected.items(), legend, strict=True):
        assert marks[label] == pytest.approx(value, rel=1e-12), name


def test_cost_histogram_at_the_level_of_an_atom(tmp_path, saved) -> None:
    # gamma M = 7 exactly: the 7th smallest cost (rounding must not give the 8th).
    costs = np.arange(1.0, 11.0)[::-1]
    plot_cost_histogram(costs, tmp_path / "h.png", gamma=0.7)
    marks = _marks(_only_figure(saved).get_axes()[0])
    assert marks["VaR 0.7 = 7.0"] == 7.0
    assert marks["CVaR 0.7 = 9.0"] == pytest.approx(7.0 + (1 + 2 + 3) / 10 / 0.3)


def test_an_infinite_cost_is_left_out_of_the_bars_but_not_out_of_the_risk(tmp_path, saved) -> None:
    # A diverged episode (+inf) cannot be binned: the bars hold the finite
    # costs; the mean and the CVaR, which see the whole tail, are +inf and
    # named in the legend without a line; the VaR, below the diverged
    # episode, stays finite and marked.
    costs = np.random.default_rng(5).gamma(2.0, size=40)
    costs[7] = np.inf
    finite = costs[np.isfinite(costs)]
    plot_cost_histogram(costs, tmp_path / "inf.png")
    (axis,) = _only_figure(saved).get_axes()
    left, width, counts = _counts(axis, finite.size)
    assert counts.size == 19  # 39 finite costs, 39 // 2 bars
    assert counts.sum() == finite.size
    assert left[0] == pytest.approx(finite.min())
    assert left[-1] + width[-1] == pytest.approx(finite.max())
    var = kolla_var(costs, 0.9)
    assert np.isfinite(var)
    assert _legend(axis)[:3] == ["mean = inf", f"VaR 0.9 = {var:.1f}", "CVaR 0.9 = inf"]
    assert _marks(axis) == {f"VaR 0.9 = {var:.1f}": pytest.approx(var, rel=1e-12)}


def test_all_infinite_statistics_are_only_named(tmp_path, saved) -> None:
    path = plot_cost_histogram(np.array([1.0, 1.0, np.inf]), tmp_path / "inf.png")
    _assert_png(path)
    (axis,) = _only_figure(saved).get_axes()
    _, _, counts = _counts(axis, 2)
    assert counts.sum() == 2  # the two finite costs, in one bar
    assert np.count_nonzero(counts) == 1
    assert _legend(axis)[:3] == ["mean = inf", "VaR 0.9 = inf", "CVaR 0.9 = inf"]
    assert "too few" in _legend(axis)[3]  # (1 - 0.9) 3 < 2
    assert _marks(axis) == {}
    # No density curve for identical costs: only the three empty legend entries.
    assert all(line.get_xydata().size == 0 for line in axis.get_lines())


# --------------------------------------------------------------------------
# plot_risk_measures
# --------------------------------------------------------------------------


def _normal_tail(mu, sigma, q):
    """E[X 1{X > q}] for X ~ N(mu, sigma^2)."""
    a = (q - mu) / sigma
    return mu * stats.norm.sf(a) + sigma * stats.norm.pdf(a)


def _closed_forms(gamma):
    """Mean, VaR and CVaR of the three distributions of Figure 1."""
    z = stats.norm.ppf(gamma)
    normal = (10.0, 10.0 + 2.0 * z, 10.0 + 2.0 * stats.norm.pdf(z) / (1 - gamma))
    k, theta = 25.0, 0.4  # gamma(k, theta): E[X 1{X > q}] = k theta P(gamma(k + 1, theta) > q)
    q = stats.gamma.ppf(gamma, k, scale=theta)
    skewed = (k * theta, q, k * theta * stats.gamma.sf(q, k + 1, scale=theta) / (1 - gamma))

    def mixture_cdf(x):
        return 0.95 * stats.norm.cdf(x, 10, 2) + 0.05 * stats.norm.cdf(x, 20, 2)

    q = optimize.brentq(lambda x: mixture_cdf(x) - gamma, 0.0, 40.0, xtol=1e-12)
    tail = (0.95 * _normal_tail(10, 2, q) + 0.05 * _normal_tail(20, 2, q)) / (1 - gamma)
    heavy = (0.95 * 10 + 0.05 * 20, q, tail)
    return {"normal": normal, "skewed": skewed, "heavy tail": heavy}


@pytest.mark.parametrize("gamma", [0.9, 0.8])
def test_risk_measures_figure_marks_mean_var_and_cvar(tmp_path, saved, gamma) -> None:
    size = 200_000
    path = plot_risk_measures(tmp_path / "f1.png", gamma=gamma)
    _assert_png(path)
    axes = _only_figure(saved).get_axes()
    assert [axis.get_title() for axis in axes] == ["normal", "skewed", "heavy tail"]
    assert axes[-1].get_xlabel() == "cost"
    closed = _closed_forms(gamma)
    shown = {}
    for axis in axes:
        name = axis.get_title()
        left, width, counts = _counts(axis, size)
        assert counts.size == 200
        assert counts.sum() == size
        right = left + width
        marks = _marks(axis)
        labels = list(marks)
        assert [label.split(" = ")[0] for label in labels] == [
            "mean",
            f"VaR {gamma}",
            f"CVaR {gamma}",
        ]
        for label, value in marks.items():
            assert label.split(" = ")[1] == f"{value:.2f}"
        assert _legend(axis) == labels
        mean, var, cvar = marks.values()
        shown[name] = (mean, var, cvar)

        # Exact brackets from the plotted histogram: every sample lies in its bar.
        assert counts @ left / size <= mean <= counts @ right / size
        below = np.cumsum(counts) / size  # F at each bar's right edge
        bar = np.searchsorted(below, gamma)  # the bar where F reaches gamma
        assert left[bar] - 1e-12 <= var <= right[bar] + 1e-12
        assert (
            var + counts @ np.maximum(left - var, 0) / size / (1 - gamma)
            <= cvar
            <= var + counts @ np.maximum(right - var, 0) / size / (1 - gamma)
        )
        # ... and the closed forms, to Monte-Carlo accuracy: the largest
        # standard error of these estimates from 200 000 samples is the heavy
        # tail's CVaR, sd((X - VaR)^+) / ((1 - gamma) sqrt(n)) ~ 0.036.
        np.testing.assert_allclose((mean, var, cvar), closed[name], atol=0.15, err_msg=name)

    # What the figure is for: the skewed cost has the normal's mean but a
    # larger CVaR; the heavy tail moves the CVaR several times more than the VaR.
    normal, skewed, heavy = shown["normal"], shown["skewed"], shown["heavy tail"]
    assert skewed[0] == pytest.approx(normal[0], abs=0.03)
    assert skewed[2] > normal[2] + 0.1
    assert heavy[2] - normal[2] > 3 * (heavy[1] - normal[1])


def test_cost_histogram_of_only_diverged_episodes_says_so(tmp_path, saved) -> None:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy once warned dividing an empty histogram
        plot_cost_histogram(np.array([np.inf, np.inf, np.inf]), tmp_path / "h.png", gamma=0.9)
    (axis,) = _only_figure(saved).get_axes()
    assert [text.get_text() for text in axis.texts] == ["no finite episode cost"]
    assert all("inf" in text for text in _legend(axis)[:3])


def test_angles_wrap_to_minus_pi_pi() -> None:
    from rs3kit.plotting import wrap_angle

    np.testing.assert_allclose(
        wrap_angle([0.0, np.pi, -np.pi, 2 * np.pi, 3 * np.pi / 2, -0.1]),
        [0.0, np.pi, np.pi, 0.0, -np.pi / 2, -0.1],
        atol=1e-12,
    )


def test_success_figure_and_the_upright_test(tmp_path) -> None:
    from rs3kit.plotting import plot_success
    from rs3kit.sim import Trajectory, ends_upright

    def episode(final: float) -> Trajectory:
        theta = np.concatenate([np.linspace(np.pi, final, 16), np.full(15, final)])
        states = np.column_stack([theta, np.zeros(31)])
        return Trajectory(states, np.zeros((30, 1)), np.zeros(30), 0.0, 0.0, np.zeros(30))

    up, near, down = episode(2 * np.pi), episode(0.3), episode(np.pi / 2)
    assert ends_upright(up, 0)
    assert ends_upright(near, 0, hold=1)
    assert not ends_upright(near, 0, tolerance=0.2, hold=1)
    assert not ends_upright(down, 0)
    for count in (3, 45):  # a long run drops the per-episode labels
        path = plot_success(
            [up, near, down] * (count // 3), tmp_path / f"s{count}.png", angle=0, dt=0.05, title="t"
        )
        assert path.stat().st_size > 5000
