"""Figures of closed-loop runs (matplotlib, drawn off-screen)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from rs3kit._validation import as_array
from rs3kit.sim import Trajectory

__all__ = [
    "plot_belief",
    "plot_belief_spread",
    "plot_cost_histogram",
    "plot_risk_fans",
    "plot_risk_front",
    "plot_risk_measures",
    "plot_risk_violations",
    "plot_success",
    "plot_trajectories",
    "show_figures",
    "wrap_angle",
]



def _save(
    plt: object, figure: object, path: str | Path, rect: tuple[float, ...] | None = None
) -> Path:
    """Lay a figure out, write it as a 110 dpi PNG, close it; the path written."""
    if rect is None:
        figure.tight_layout()  # type: ignore[attr-defined]
    else:
        figure.tight_layout(rect=rect)  # type: ignore[attr-defined]
    target = Path(path)
    figure.savefig(target, dpi=110)  # type: ignore[attr-defined]
    plt.close(figure)  # type: ignore[attr-defined]
    return target

def show_figures(name: str, *, folder: str | Path = "rs3kit-output/tutorials") -> list[Path]:
    """Show the open figures in a window, or save them where there is no display.

    The last line of every tutorial: run as a script with an interactive
    matplotlib backend, the figures open in windows; with a non-interactive
    one (no display, ``MPLBACKEND=Agg``) they are written to
    ``folder/NAME-1.png``, ``NAME-2.png``, ... and their paths printed. In the
    documentation build (sphinx-gallery captures the figures itself) it does
    nothing.

    Parameters
    ----------
    name : str
        The prefix of the files (the tutorial's name).
    folder : str or pathlib.Path, default "rs3kit-output/tutorials"
        Where to save them.

    Returns
    -------
    list of pathlib.Path
        The files written (empty when shown or in the documentation build).
    """
    import sys

    if "sphinx_gallery" in sys.modules:
        return []
    import matplotlib
    import matplotlib.pyplot as plt

    backend = matplotlib.get_backend().lower()
    if backend not in _NON_INTERACTIVE:  # a window, or a notebook's inline figures
        plt.show()
        return []
    target = Path(folder)
    target.mkdir(parents=True, exist_ok=True)
    written = []
    for index, number in enumerate(plt.get_fignums(), start=1):
        path = target / f"{name}-{index}.png"
        plt.figure(number).savefig(path, dpi=110)
        written.append(path)
    if written:
        count = f"{len(written)} figure{'s' if len(written) > 1 else ''}"
        print(f"saved {count} to {target} (no display): {', '.join(p.name for p in written)}")
    plt.close("all")
    return written


_NON_INTERACTIVE = {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"}


def _pyplot():  # noqa: ANN202 (matplotlib's module)
    """Import pyplot with the off-screen backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_trajectories(
    trajectories: Sequence[Trajectory],
    path: str | Path,
    *,
    state_names: Sequence[str],
    control_names: Sequence[str],
    dt: float,
    angles: Sequence[int] = (),
    title: str | None = None,
) -> Path:
    """Plot the states and controls of many realisations, one panel per signal.

    Parameters
    ----------
    trajectories : sequence of Trajectory
        The episodes (the same length).
    path : str or pathlib.Path
        The PNG to write.
    state_names, control_names : sequence of str
        Panel titles.
    dt : float
        The time step, for the time axis.
    angles : sequence of int, default ()
        Angular states, drawn unwrapped along time (:func:`numpy.unwrap`) and
        shifted by whole turns so that every episode starts on the branch of
        the first one's start (taken in ``[-pi, pi)``): episodes that start
        together are drawn from one point, and the way each one turns stays
        visible (an upright pendulum ends at a multiple of ``2 pi``, marked
        by the grid).
    title : str, optional
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    plt = _pyplot()
    names = [*state_names, *control_names]
    figure, axes = plt.subplots(len(names), 1, figsize=(7, 1.8 * len(names) + 0.4), sharex=True)
    axes = np.atleast_1d(axes)
    alpha = float(np.clip(2.0 / np.sqrt(max(len(trajectories), 1)), 0.15, 0.8))  # few: darker
    unwrapped = {
        i: _unwrapped([t.states[:, i] for t in trajectories])
        for i in angles
        if i < len(state_names)
    }
    for e, trajectory in enumerate(trajectories):
        time = dt * np.arange(trajectory.states.shape[0])
        for i in range(len(state_names)):
            values = unwrapped[i][e] if i in unwrapped else trajectory.states[:, i]
            axes[i].plot(time, values, color="C0", alpha=alpha, lw=0.9)
        for j in range(len(control_names)):
            # Control k holds over [t_k, t_k+1): repeat the last one at the end
            # so that its interval is drawn too.
            held = np.append(trajectory.controls[:, j], trajectory.controls[-1:, j])
            axes[len(state_names) + j].step(
                time, held, where="post", color="C1", alpha=alpha, lw=0.9
            )
    for i, (axis, name) in enumerate(zip(axes, names, strict=True)):
        axis.set_ylabel(f"{name} (unwrapped)" if i in unwrapped else name)
        if i in unwrapped:
            low, high, ticks = _turn_ticks(unwrapped[i])
            axis.set_ylim(low, high)
            if ticks.size >= 2:
                axis.set_yticks(ticks, [_pi_label(tick) for tick in ticks])
            axis.yaxis.grid(True, color="0.85", lw=0.6)
    axes[-1].set_xlabel("time [s]")
    if title:
        figure.suptitle(title)
    return _save(plt, figure, path)


def wrap_angle(angle: ArrayLike) -> np.ndarray:
    """Wrap angles to ``(-pi, pi]``.

    Parameters
    ----------
    angle : array_like of shape (...)
        Angles in radians.

    Returns
    -------
    ndarray of shape (...)
        The same angles in ``(-pi, pi]``, the input's shape.

    Examples
    --------
    >>> wrap_angle([2 * np.pi, -np.pi, 3 * np.pi / 2]).round(4).tolist()
    [0.0, 3.1416, -1.5708]
    """
    values = np.asarray(angle, dtype=float)
    return np.pi - np.mod(np.pi - values, 2 * np.pi)


def _unwrapped(series: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Each episode's angle ``(K + 1,)`` unwrapped along time, all starting on one branch.

    The branch is the one where the first episode's start lies in
    ``[-pi, pi)``; every other episode is shifted by whole turns to start as
    near to it as its own start allows.
    """
    unwrapped = [np.unwrap(np.asarray(values, dtype=float)) for values in series]
    starts = [values[0] for values in unwrapped if values.size and np.isfinite(values[0])]
    if not starts:
        return unwrapped
    reference = -wrap_angle(-starts[0])  # in [-pi, pi)
    if reference > np.pi - 1e-9:  # pi itself, up to rounding: -pi
        reference -= 2 * np.pi
    turn = 2 * np.pi
    return [
        values - turn * np.round((values[0] - reference) / turn)
        if values.size and np.isfinite(values[0])
        else values
        for values in unwrapped
    ]


def _turn_ticks(series: Sequence[np.ndarray]) -> tuple[float, float, np.ndarray]:
    """The limits of an angle panel, and the multiples of pi inside them (at most nine)."""
    finite = np.concatenate([values[np.isfinite(values)] for values in series])
    if finite.size == 0:
        return -1.15 * np.pi, 1.15 * np.pi, np.pi * np.arange(-1.0, 2.0)
    low, high = finite.min() - 0.15 * np.pi, finite.max() + 0.15 * np.pi
    first, last = int(np.ceil(low / np.pi)), int(np.floor(high / np.pi))
    step = max(1, int(np.ceil((last - first) / 8)))
    return float(low), float(high), np.pi * np.arange(first, last + 1, step, dtype=float)


def _pi_label(value: float) -> str:
    """``-2pi``, ``-pi``, ``0``, ``pi``, ``3pi``."""
    k = round(value / np.pi)
    if k == 0:
        return "0"
    return f"{'-' if k < 0 else ''}{'' if abs(k) == 1 else abs(k)}pi"


def plot_success(
    trajectories: Sequence[Trajectory],
    path: str | Path,
    *,
    angle: int,
    dt: float,
    tolerance: float = 0.5,
    hold: int = 10,
    title: str | None = None,
) -> Path:
    """Show at a glance which episodes swung up and stayed up.

    One row per episode, time along the row, the colour the distance from
    upright ``|wrap(theta)|`` (dark near the goal, light hanging down); the
    rows are labelled with the episode number and ``ok`` (its last ``hold``
    states within ``tolerance`` of upright, :func:`~rs3kit.sim.ends_upright`)
    or ``FAIL``.

    Parameters
    ----------
    trajectories : sequence of Trajectory
        The episodes.
    path : str or pathlib.Path
        The PNG to write.
    angle : int
        Index of the angle state (0 = upright).
    dt : float
        The time step.
    tolerance : float, default 0.5
        Upright means ``|wrap(theta)| < tolerance`` (radians; see
        :func:`~rs3kit.sim.ends_upright`).
    hold : int, default 10
        States at the end of an episode that must all be upright (at most
        the episode's).
    title : str, optional
        The figure's title (the count of upright episodes is added).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from rs3kit.sim import ends_upright

    if len(trajectories) == 0:
        message = "trajectories is empty: there is no episode to plot"
        raise ValueError(message)
    plt = _pyplot()
    rows = [np.abs(wrap_angle(t.states[:, angle])) for t in trajectories]
    length = max(row.shape[0] for row in rows)
    image = np.full((len(rows), length), np.nan)
    for index, row in enumerate(rows):
        image[index, : row.shape[0]] = row
    upright = [ends_upright(t, angle, tolerance=tolerance, hold=hold) for t in trajectories]
    figure, axis = plt.subplots(figsize=(7, 1.2 + 0.22 * len(rows)))
    shown = axis.imshow(
        image,
        aspect="auto",
        cmap="viridis",
        vmin=0.0,
        vmax=np.pi,
        extent=(0.0, dt * length, len(rows) - 0.5, -0.5),
        interpolation="nearest",
    )
    axis.set_yticks(
        range(len(rows)), [f"{i} {'ok' if ok else 'FAIL'}" for i, ok in enumerate(upright)]
    )
    for tick, ok in zip(axis.get_yticklabels(), upright, strict=True):
        tick.set_color("k" if ok else "C3")
    if len(rows) > 40:
        axis.set_yticks([])
    axis.set_xlabel("time [s]")
    axis.set_ylabel("episode")
    bar = figure.colorbar(shown, ax=axis, ticks=[0, np.pi / 2, np.pi])
    bar.ax.set_yticklabels(["upright", "pi/2", "down"])
    bar.set_label("|theta| (wrapped)")
    count = (
        f"{sum(upright)} of {len(upright)} episodes upright at the end "
        f"(|theta| < {tolerance:g} rad in the last {hold} states)"
    )
    axis.set_title(f"{title}\n{count}" if title else count, fontsize="medium")
    return _save(plt, figure, path)


def plot_belief(
    trajectory: Trajectory,
    path: str | Path,
    *,
    names: Sequence[str],
    dt: float,
    true_parameters: ArrayLike | None = None,
    title: str | None = None,
) -> Path:
    """Plot an estimator's posterior mean with +-3 sigma bands against the ground truth.

    One panel per entry of the augmented state ``y = [x, phi]``: the true
    state (solid), the belief's mean (dotted) and its ``+-3 sigma`` band;
    for an estimated parameter, the true value as a horizontal line (the
    parameter estimate over time).

    Parameters
    ----------
    trajectory : Trajectory
        An episode run with an estimator (``belief_mean`` and ``belief_std``
        recorded).
    path : str or pathlib.Path
        The PNG to write.
    names : sequence of str
        Names of the ``d`` entries (states, then estimated parameters).
    dt : float
        The time step.
    true_parameters : array_like of shape (d - nx,), optional
        The true values of the estimated parameters.
    title : str, optional
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    ValueError
        If the trajectory has no belief record or ``names`` has the wrong
        length.
    """
    if trajectory.belief_mean is None or trajectory.belief_std is None:
        message = "the trajectory has no belief: simulate it with an estimator"
        raise ValueError(message)
    mean, std = trajectory.belief_mean, trajectory.belief_std
    d, nx = mean.shape[1], trajectory.states.shape[1]
    if len(names) != d:
        message = f"names has {len(names)} entries, the belief {d}"
        raise ValueError(message)
    truth = np.zeros(0) if true_parameters is None else np.asarray(true_parameters, float)
    plt = _pyplot()
    figure, axes = plt.subplots(d, 1, figsize=(7, 1.8 * d), sharex=True)
    axes = np.atleast_1d(axes)
    time = dt * np.arange(mean.shape[0])
    for i, axis in enumerate(axes):
        axis.fill_between(
            time, mean[:, i] - 3 * std[:, i], mean[:, i] + 3 * std[:, i], color="C0", alpha=0.25
        )
        axis.plot(time, mean[:, i], ":", color="C0", label="posterior mean")
        if i < nx:
            axis.plot(time, trajectory.states[:, i], color="k", lw=1.0, label="truth")
        elif i - nx < truth.shape[0]:
            axis.axhline(truth[i - nx], color="k", lw=1.0, label="truth")
        axis.set_ylabel(names[i])
    axes[0].legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel("time [s]")
    if title:
        figure.suptitle(title, fontsize="medium")
    return _save(plt, figure, path)


def plot_cost_histogram(
    costs: ArrayLike, path: str | Path, *, gamma: float = 0.9, title: str | None = None
) -> Path:
    """Plot a histogram of episode costs with a kernel density estimate, mean, VaR and CVaR.

    The legend says how many episodes the CVaR averages (the note of ``_tail_note``),
    and warns where they are fewer than two: with 10 episodes, CVaR(0.9) is
    the single worst one.

    Parameters
    ----------
    costs : array_like of shape (E,)
        Episode costs.
    path : str or pathlib.Path
        The PNG to write.
    gamma : float, default 0.9
        The risk level of the marked VaR and CVaR.
    title : str, optional
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from scipy.stats import gaussian_kde

    from rs3kit.risk import CVaR, VaR

    plt = _pyplot()
    values = as_array(costs, "costs", ndim=1)
    finite = values[np.isfinite(values)]
    figure, axis = plt.subplots(figsize=(7.5, 3.5))
    if finite.size:
        bins = min(30, max(5, finite.size // 2))
        axis.hist(finite, bins=bins, density=True, color="C0", alpha=0.5)
    else:  # every episode diverged: nothing to bin, the legend says why
        axis.text(0.5, 0.5, "no finite episode cost", ha="center", transform=axis.transAxes)
    if finite.size >= 20 and np.ptp(finite) > 0:  # a density estimate of a few means little
        grid = np.linspace(finite.min(), finite.max(), 200)
        axis.plot(grid, gaussian_kde(finite)(grid), color="C0")
    row = values[None, :]
    for label, value, colour, style in (
        ("mean", float(values.mean()), "k", "--"),
        (f"VaR {gamma}", float(VaR(gamma)(row)[0]), "C1", ":"),
        (f"CVaR {gamma}", float(CVaR(gamma)(row)[0]), "C3", "--"),
    ):
        if np.isfinite(value):
            axis.axvline(value, color=colour, ls=style, lw=1.6, label=f"{label} = {value:.1f}")
        else:
            axis.plot([], [], color=colour, ls=style, label=f"{label} = {value}")
    axis.plot([], [], " ", label=_tail_note(gamma, values.size))
    axis.set_xlabel("episode cost")
    axis.set_ylabel("density")
    if title:
        axis.set_title(title, fontsize="medium")
    axis.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    return _save(plt, figure, path)


def _tail_note(gamma: float, episodes: int) -> str:
    """What the CVaR of ``episodes`` costs at level ``gamma`` averages, for a figure's legend.

    The empirical CVaR is the mean of the worst ``(1 - gamma) E`` costs (the
    one at the VaR counted in part); below two the estimate rests on one or
    two episodes, which the note says.

    Parameters
    ----------
    gamma : float
        The risk level, in ``[0, 1)``.
    episodes : int
        The number of costs ``E``.

    Returns
    -------
    str
        The note (two or three lines).

    Examples
    --------
    >>> print(_tail_note(0.9, 40))
    CVaR 0.9: the mean of
    the worst 4 of 40 episodes
    >>> print(_tail_note(0.9, 10))
    CVaR 0.9: the worst 1 of 10
    episodes alone; too few
    for a tail estimate (< 2)
    """
    tail = round((1.0 - gamma) * episodes, 6)
    if tail >= 2:
        return f"CVaR {gamma}: the mean of\nthe worst {tail:g} of {episodes} episodes"
    if tail > 1:
        return (
            f"CVaR {gamma}: the mean of the\nworst {tail:g} of {episodes} episodes; too few\n"
            "for a tail estimate (< 2)"
        )
    return (
        f"CVaR {gamma}: the worst 1 of {episodes}\nepisode{'s' if episodes > 1 else ''} alone; "
        "too few\nfor a tail estimate (< 2)"
    )


def plot_risk_measures(path: str | Path, *, gamma: float = 0.9, seed: int = 0) -> Path:
    """Plot the paper's Figure 1: mean, VaR and CVaR on three cost distributions.

    A normal cost; a right-skewed (gamma) cost with the same mean and
    variance, which the symmetric measures cannot tell apart from it; and the
    normal cost with 5 % of heavy tail added beyond its VaR, which moves the
    CVaR but hardly the VaR.

    Parameters
    ----------
    path : str or pathlib.Path
        The PNG to write.
    gamma : float, default 0.9
        The risk level.
    seed : int, default 0
        Seeds the samples the statistics are estimated from.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from rs3kit.risk import CVaR, Expectation, VaR

    plt = _pyplot()
    rng = np.random.default_rng(seed)
    size = 200_000
    normal = rng.normal(10.0, 2.0, size)
    # gamma(k, theta) with mean k theta = 10 and variance k theta^2 = 4.
    skewed = rng.gamma(25.0, 0.4, size)
    tail = np.where(rng.random(size) < 0.05, rng.normal(20.0, 2.0, size), normal)
    figure, axes = plt.subplots(3, 1, figsize=(6, 6), sharex=True)
    for axis, (name, samples) in zip(
        axes, (("normal", normal), ("skewed", skewed), ("heavy tail", tail)), strict=True
    ):
        axis.hist(samples, bins=200, density=True, color="0.7")
        row = samples[None, :]
        for label, measure, colour in (
            ("mean", Expectation(), "k"),
            (f"VaR {gamma}", VaR(gamma), "C1"),
            (f"CVaR {gamma}", CVaR(gamma), "C3"),
        ):
            value = float(measure(row)[0])
            axis.axvline(value, color=colour, ls="--", label=f"{label} = {value:.2f}")
        axis.set_title(name, fontsize=9)
        axis.legend(fontsize=7)
    axes[-1].set_xlabel("cost")
    return _save(plt, figure, path)


def plot_risk_fans(
    results: Sequence[object],
    path: str | Path,
    *,
    discs: Sequence[Sequence[float]] = (),
    position: tuple[int, int] = (0, 1),
    bounds: Sequence[Sequence[float]] = (),
    dt: float = 1.0,
    names: tuple[str, str] = ("x", "y"),
    episodes: int = 60,
    title: str | None = None,
) -> Path:
    """Trajectory fans of several methods on one task: violating episodes in red.

    With ``discs``, each panel draws the episodes' paths in the plane of the
    states ``position`` over the discs; with only ``bounds`` (a track), the
    bounded state against time between its limits.

    Parameters
    ----------
    results : sequence of RiskTaskResult
        One per method, recorded (``states`` of shape ``(E, K + 1, nx)``).
    path : str or pathlib.Path
        The PNG to write.
    discs : sequence of (c_1, c_2, r), default ()
        The discs to draw.
    position : tuple of int, default (0, 1)
        The states of the discs' plane.
    bounds : sequence of (state, lower, upper), default ()
        The limits; the first one is drawn when there are no discs.
    dt : float, default 1.0
        The time step (for a track's time axis).
    names : tuple of str, default ("x", "y")
        The axes' labels (the plane's, or the bounded state's first).
    episodes : int, default 60
        The first episodes of each method drawn.
    title : str, optional
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    plt = _pyplot()
    from matplotlib.patches import Circle

    count = len(results)
    height = 1.8
    if discs:  # panels as tall as the plane's paths and discs make them
        first = np.asarray(results[0].states)  # type: ignore[attr-defined]
        xy = np.concatenate([first[:, :, list(position)].reshape(-1, 2), np.asarray(discs)[:, :2]])
        radius = float(np.max(np.asarray(discs)[:, 2]))
        spans = xy.max(axis=0) - xy.min(axis=0) + 2 * radius
        height = float(np.clip(6.5 * spans[1] / max(spans[0], 1e-9), 1.2, 5.0)) + 0.6
    figure, axes = plt.subplots(
        count, 1, figsize=(7.5, height * count + 0.5), sharex=True, sharey=True
    )
    axes = np.atleast_1d(axes)
    for axis, result in zip(axes, results, strict=True):
        states = np.asarray(result.states)  # type: ignore[attr-defined]
        violated = np.asarray(result.violated)  # type: ignore[attr-defined]
        shown = min(episodes, states.shape[0])
        for e in range(shown):
            colour, alpha, order = ("C3", 0.8, 3) if violated[e] else ("C0", 0.35, 2)
            if discs:
                axis.plot(
                    *states[e][:, list(position)].T, color=colour, alpha=alpha, lw=0.8, zorder=order
                )
            else:
                time = dt * np.arange(states.shape[1])
                axis.plot(
                    time,
                    states[e][:, int(bounds[0][0])],
                    color=colour,
                    alpha=alpha,
                    lw=0.8,
                    zorder=order,
                )
        for c1, c2, radius in discs:
            axis.add_patch(Circle((c1, c2), radius, color="0.4", alpha=0.6, zorder=1))
        if not discs and bounds:
            for limit in bounds[0][1:]:
                axis.axhline(limit, color="0.3", lw=1.5)
        if discs:  # the bulk of the paths and the discs, not a rare excursion
            plane = states[:shown][:, :, list(position)].reshape(-1, 2)
            table = np.asarray(discs, dtype=float)
            low = np.minimum(np.percentile(plane, 1, axis=0), (table[:, :2] - table[:, 2:]).min(0))
            high = np.maximum(
                np.percentile(plane, 99, axis=0), (table[:, :2] + table[:, 2:]).max(0)
            )
            axis.set_xlim(low[0] - 0.2, high[0] + 0.2)
            axis.set_ylim(low[1] - 0.2, high[1] + 0.2)
        rate = float(violated.mean())
        method = result.method  # type: ignore[attr-defined]
        axis.set_title(f"{method}: {100 * rate:.0f} % of {states.shape[0]} violate", fontsize=10)
        axis.set_ylabel(names[1] if discs else names[0])
        if discs:
            axis.set_aspect("equal", adjustable="box")
    axes[-1].set_xlabel(names[0] if discs else "time [s]")
    if title:
        figure.suptitle(title, fontsize=10)
    return _save(plt, figure, path, rect=(0.0, 0.0, 1.0, 0.98))


def plot_risk_violations(
    worst: Sequence[ArrayLike],
    methods: Sequence[str],
    path: str | Path,
    *,
    names: Sequence[str],
    title: str | None = None,
) -> Path:
    """Each constraint's worst value per episode, method by method (above 0: violated).

    Parameters
    ----------
    worst : sequence of array_like of shape (E, n_constraints)
        One array per method: the worst value of each constraint in each
        episode.
    methods : sequence of str
        The methods' names.
    path : str or pathlib.Path
        The PNG to write.
    names : sequence of str
        The constraints' names ``(n_constraints,)``.
    title : str, optional
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    plt = _pyplot()
    arrays = [np.asarray(w, dtype=float) for w in worst]
    count = len(names)
    figure, axes = plt.subplots(1, count, figsize=(1.2 + 0.75 * len(methods) * count, 3.6))
    axes = np.atleast_1d(axes)
    positions = np.arange(len(methods))
    for c, (axis, name) in enumerate(zip(axes, names, strict=True)):
        for m, values in enumerate(arrays):
            column = values[:, c]
            jitter = np.random.default_rng(m).uniform(-0.25, 0.25, column.shape[0])
            colours = np.where(column > 0, "C3", "C0")
            axis.scatter(m + jitter, column, s=5, c=colours, alpha=0.5, lw=0)
            share = float((column > 0).mean())
            axis.text(
                m,
                1.02,
                f"{100 * share:.0f} %",
                transform=axis.get_xaxis_transform(),
                ha="center",
                fontsize=8,
            )
        axis.axhline(0.0, color="0.3", lw=1)
        axis.set_xticks(positions, list(methods), rotation=45, fontsize=8)
        axis.set_title(name, fontsize=9, pad=14)
    axes[0].set_ylabel("worst value per episode")
    if title:
        figure.suptitle(title, fontsize=10)
    return _save(plt, figure, path)


def plot_risk_front(
    points: Sequence[dict[str, object]],
    path: str | Path,
    *,
    title: str | None = None,
) -> Path:
    """Violation rate against mean cost, one line per family, with bootstrap intervals.

    Parameters
    ----------
    points : sequence of dict
        One per setting: ``family`` (``"risk-neutral"`` or ``"RS3"``),
        ``label``, ``mean``, ``violation_rate`` and their intervals
        ``mean_ci`` and ``violation_rate_ci`` (``[low, high]``).
    path : str or pathlib.Path
        The PNG to write.
    title : str, optional
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(7.0, 4.6))
    for family, colour in (("risk-neutral", "C0"), ("RS3", "C3")):
        chosen = [p for p in points if p["family"] == family]
        if not chosen:
            continue
        chosen.sort(key=lambda p: float(p["mean"]))  # type: ignore[arg-type]
        x = np.array([float(p["mean"]) for p in chosen])  # type: ignore[arg-type]
        y = np.array([float(p["violation_rate"]) for p in chosen])  # type: ignore[arg-type]
        x_ci = np.array([p["mean_ci"] for p in chosen], dtype=float)
        y_ci = np.array([p["violation_rate_ci"] for p in chosen], dtype=float)
        axis.errorbar(
            x,
            y,
            xerr=np.abs(x_ci.T - x),
            yerr=np.abs(y_ci.T - y),
            fmt="o-",
            color=colour,
            ms=4,
            lw=1,
            capsize=2,
            label=family,
        )
        for point, xi, yi in zip(chosen, x, y, strict=True):
            axis.annotate(
                str(point["label"]), (xi, yi), xytext=(3, 3), textcoords="offset points", fontsize=6
            )
    axis.set_xlabel("mean episode cost (90 % bootstrap interval)")
    axis.set_ylabel("violation rate (episodes)")
    axis.legend(fontsize=8)
    axis.grid(alpha=0.3)
    if title:
        axis.set_title(title, fontsize=10)
    return _save(plt, figure, path)


def plot_belief_spread(
    spreads: Sequence[ArrayLike],
    methods: Sequence[str],
    path: str | Path,
    *,
    names: Sequence[str],
    prior: ArrayLike,
    dt: float,
    title: str | None = None,
) -> Path:
    """The belief's spread over each uncertain parameter through the episodes.

    Parameters
    ----------
    spreads : sequence of array_like of shape (E, K + 1, n_estimated)
        One array per method: the belief's standard deviation of each
        estimated parameter at every step of every episode.
    methods : sequence of str
        The methods' names.
    path : str or pathlib.Path
        The PNG to write.
    names : sequence of str
        The parameters' names ``(n_estimated,)``.
    prior : array_like of shape (n_estimated,)
        The prior's standard deviations (a dashed line).
    dt : float
        The time step, for the time axis.
    title : str, optional
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    plt = _pyplot()
    arrays = [np.asarray(s, dtype=float) for s in spreads]
    prior_std = np.asarray(prior, dtype=float)
    count = len(names)
    figure, axes = plt.subplots(1, count, figsize=(3.6 * count + 0.6, 3.4), squeeze=False)
    for c, (axis, name) in enumerate(zip(axes[0], names, strict=True)):
        for m, (values, method) in enumerate(zip(arrays, methods, strict=True)):
            if values.size == 0:
                continue
            column = values[:, :, c]
            time = dt * np.arange(column.shape[1])
            low, median, high = np.percentile(column, [10, 50, 90], axis=0)
            axis.fill_between(time, low, high, color=f"C{m}", alpha=0.2, lw=0)
            axis.plot(time, median, color=f"C{m}", lw=1.2, label=f"{method} (median, 10-90 %)")
        axis.axhline(prior_std[c], color="0.4", ls="--", lw=1, label="prior")
        axis.set_yscale("log")
        axis.set_xlabel("time (s)")
        axis.set_title(name, fontsize=9)
    axes[0][0].set_ylabel("belief standard deviation")
    axes[0][0].legend(fontsize=7)
    if title:
        figure.suptitle(title, fontsize=10)
    return _save(plt, figure, path)
