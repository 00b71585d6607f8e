"""A new user's first hour with the API: examples that run, names that agree, clear errors.

Each test here failed before the fix it covers (issue 31): the RiskMeasure
docstring's own example failed its contract; the risk page had no numeric
constraints; the README's module table and the top-level exports missed
classes; the Rollout protocol and the rollouts named their third argument
differently; ``pendulum_network`` seeded torch's global generators;
``search_step`` named ``weights`` for a bad ``risk``.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import pkgutil
import re
from importlib.util import find_spec
from pathlib import Path

import numpy as np
import pytest

import rs3kit
from rs3kit.compile import (
    CompiledRollout,
    ConstrainedRollout,
    RecordingRollout,
    Rollout,
    SteppedRollout,
    compile_rollout,
)
from rs3kit.costs import Cost, QuadraticCost
from rs3kit.exceptions import ShapeError
from rs3kit.risk import RiskMeasure
from rs3kit.sampling import Gaussian
from rs3kit.search import search_step
from rs3kit.shape import Exponential
from rs3kit.systems import Pendulum
from rs3kit.testing import check_risk_measure

ROOT = Path(__file__).resolve().parents[1]
HAS_TORCH = find_spec("torch") is not None


def _run_doctests(text: str, name: str) -> tuple[doctest.TestResults, dict]:
    """Run the ``>>>`` examples of ``text`` in a fresh namespace; return the results and it."""
    test = doctest.DocTestParser().get_doctest(text, {}, name, name, 0)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    runner.run(test, clear_globs=False)
    return runner.summarize(verbose=False), test.globs


# -- 1. the RiskMeasure docstring's own example ------------------------------


def _docstring_measure() -> type[RiskMeasure]:
    """The ``MeanOfTwoWorst`` class of the ``RiskMeasure`` docstring, built from its example."""
    results, namespace = _run_doctests(RiskMeasure.__doc__ or "", "RiskMeasure")
    assert results.attempted > 0
    assert results.failed == 0
    assert "MeanOfTwoWorst" in namespace, "the RiskMeasure docstring lost its example"
    return namespace["MeanOfTwoWorst"]


def test_the_risk_measure_example_of_the_docstring_passes_its_contract() -> None:
    measure = _docstring_measure()()
    check_risk_measure(measure, rng=np.random.default_rng(1))  # and seed 0 in the docstring


def test_the_docstring_example_is_the_weighted_mean_of_the_two_worst() -> None:
    """Against a loop over the rows: the two worst scenarios of positive weight, weighted."""
    measure = _docstring_measure()()
    rng = np.random.default_rng(2)
    costs = rng.normal(size=(25, 30))
    weights = rng.dirichlet(np.ones(30))
    weights[rng.choice(30, size=8, replace=False)] = 0.0
    weights /= weights.sum()
    expected = []
    for row in costs:
        kept = [(c, w) for c, w in zip(row, weights, strict=True) if w > 0]
        worst = sorted(kept)[-2:]
        expected.append(sum(c * w for c, w in worst) / sum(w for _, w in worst))
    np.testing.assert_allclose(measure(costs, weights), expected, rtol=1e-12)
    unweighted = [np.mean(sorted(row)[-2:]) for row in costs]
    np.testing.assert_allclose(measure(costs), unweighted, rtol=1e-12)


def test_the_risk_measure_page_documents_evaluate_and_weights_none() -> None:
    doc = inspect.getdoc(RiskMeasure) or ""
    assert "_evaluate(costs, weights)" in doc
    assert re.search(r"``None``.*uniform weights ``1 / M``", doc, re.DOTALL)
    assert "ndarray of shape (N, M)" in doc
    assert "ndarray of shape (M,), or None" in doc
    assert "weight 0" in doc


# -- 4. numeric constraints on the risk page ---------------------------------


def test_the_risk_page_shows_a_numeric_cost_with_constraints_that_runs() -> None:
    text = (ROOT / "docs" / "guide" / "risk.rst").read_text()
    assert "Constraints of a numeric cost" in text
    section = text[text.index("Constraints of a numeric cost") :]
    assert "n_constraints = 2" in section
    assert "def _constraints(self, x, u)" in section
    assert "constraint=constraint" in section  # given to the controller
    results, namespace = _run_doctests(text, "docs/guide/risk.rst")
    assert results.failed == 0
    assert results.attempted >= 20
    cost = namespace["cost"]
    assert isinstance(cost, Cost)
    assert type(cost).n_constraints == 2


# -- 5. the README's module table and the top-level exports ------------------

# Modules whose classes need not all be in the table, and why.
NOT_IN_TABLE = {
    # The paper's experiments: 18 settings and result records, listed in the
    # API reference; the table names the entry points.
    "rs3kit.experiments",
}
# Modules without a row: the command line has its own README section.
NO_ROW = {"rs3kit.cli", "rs3kit.baselines"}


def _table() -> dict[str, str]:
    """The README's "What is here" table: each module named in a row's first cell, to its row."""
    text = (ROOT / "README.md").read_text()
    start = text.index("## What is here")
    end = text.index("\n## ", start + 1)
    rows: dict[str, str] = {}
    for line in text[start:end].splitlines():
        cells = line.split("|")
        if len(cells) < 4 or set(cells[1].strip()) <= {"-"} or "module" in cells[1]:
            continue
        for module in re.findall(r"`([\w.]+)`", cells[1]):
            rows[module] = line
    return rows


def _public_modules() -> list[str]:
    """Every public module directly under ``rs3kit`` (and ``rs3kit.baselines.sdpg``)."""
    names = [
        f"rs3kit.{info.name}"
        for info in pkgutil.iter_modules(rs3kit.__path__)
        if not info.name.startswith("_")
    ]
    return sorted(set(names) - NO_ROW | {"rs3kit.baselines.sdpg"})


def test_every_public_module_has_a_row_in_the_readme_table() -> None:
    missing = [name for name in _public_modules() if name not in _table()]
    assert not missing, f"add a row to README.md's 'What is here' table: {missing}"


@pytest.mark.parametrize("name", sorted(set(_public_modules()) - NOT_IN_TABLE))
def test_the_readme_table_names_every_public_class(name: str) -> None:
    if name == "rs3kit.baselines.sdpg" and not HAS_TORCH:
        pytest.skip("rs3kit.baselines.sdpg needs torch")
    module = importlib.import_module(name)
    row = _table()[name]
    classes = [symbol for symbol in module.__all__ if inspect.isclass(getattr(module, symbol))]
    missing = [symbol for symbol in classes if f"`{symbol}`" not in row]
    assert not missing, f"README.md's row for {name} does not name {missing}"


def test_the_readme_table_names_the_colored_noise_gaussian() -> None:
    assert "`colored_noise_gaussian`" in _table()["rs3kit.sampling"]


# The rule: the top level re-exports every class of these families (the parts
# a controller is composed of), the search functions and two exceptions.
TOP_FAMILIES = ("rs3kit.risk", "rs3kit.shape", "rs3kit.sampling", "rs3kit.policies")
TOP_MODULES = ("rs3kit.search", "rs3kit.mpc")
TOP_FUNCTIONS = {"search_step", "search_loop", "run_search", "polyak_average"}
TOP_OTHERS = {"ShapeError", "StepSizeWarning", "__version__"}


def _family_classes() -> dict[str, object]:
    classes: dict[str, object] = {}
    for name in TOP_FAMILIES + TOP_MODULES:
        module = importlib.import_module(name)
        for symbol in module.__all__:
            value = getattr(module, symbol)
            if inspect.isclass(value):
                classes[symbol] = value
    return classes


def test_the_top_level_exports_every_class_of_the_controller_families() -> None:
    classes = _family_classes()
    missing = sorted(set(classes) - set(rs3kit.__all__))
    assert not missing, f"rs3kit/__init__.py does not export {missing}"
    for symbol, value in classes.items():
        assert getattr(rs3kit, symbol) is value, symbol
    for symbol in ("Elite", "ColoredGaussian", "SplinePolicy", "RiskConstraint", "ActInfo"):
        assert symbol in rs3kit.__all__


def test_the_top_level_exports_nothing_outside_the_rule() -> None:
    allowed = set(_family_classes()) | TOP_FUNCTIONS | TOP_OTHERS
    assert set(rs3kit.__all__) == allowed
    from rs3kit import exceptions, search

    for symbol in TOP_FUNCTIONS:
        assert getattr(rs3kit, symbol) is getattr(search, symbol)
    for symbol in ("ShapeError", "StepSizeWarning"):
        assert getattr(rs3kit, symbol) is getattr(exceptions, symbol)


# -- 6. one name for the rollouts' third argument ----------------------------

PROTOCOL = {
    "__call__": Rollout.__call__,
    "trajectories": RecordingRollout.trajectories,
    "costs_and_violations": ConstrainedRollout.costs_and_violations,
}


def _rollouts() -> list[object]:
    """The built-in rollouts of one problem: fused C, fused numpy, stepped, torch."""
    model, cost = Pendulum(), QuadraticCost([1.0, 0.1], [0.01], [np.pi, 0.0], angles=(0,))
    found = [
        compile_rollout(model, cost, 6),
        compile_rollout(model, cost, 6, backend="numpy"),
        compile_rollout(model, cost, 6, stepped=True),
    ]
    if HAS_TORCH:
        found.append(compile_rollout(model, cost, 6, backend="torch"))
    return found


def _parameters(function: object, kind: str = "positional") -> list[str]:
    """The parameters a caller may pass positionally (or only by keyword)."""
    keyword = inspect.Parameter.KEYWORD_ONLY
    return [
        name
        for name, parameter in inspect.signature(function).parameters.items()  # type: ignore[arg-type]
        if name != "self" and (parameter.kind == keyword) == (kind == "keyword")
    ]


def test_the_protocols_and_every_rollout_name_the_arguments_alike() -> None:
    classes = [CompiledRollout, SteppedRollout]
    if HAS_TORCH:
        from rs3kit.compile import TorchRollout

        classes.append(TorchRollout)
    for method, reference in PROTOCOL.items():
        assert _parameters(reference) == ["x0", "params", "blocks", "noise"], method
        for cls in classes:
            assert _parameters(getattr(cls, method)) == _parameters(reference), (cls, method)
            # Beyond the protocol, every built-in predicts in closed loop on request.
            assert _parameters(getattr(cls, method), "keyword") == ["tube"], (cls, method)
    from rs3kit.compile.numpy_backend import numpy_rollout

    assert _parameters(numpy_rollout)[2:5] == ["x0", "params", "blocks"]


def test_every_rollout_takes_its_arguments_by_keyword() -> None:
    rng = np.random.default_rng(3)
    x0 = rng.normal(size=(4, 2))
    params = np.tile(Pendulum().nominal_parameters, (4, 1))
    blocks = rng.normal(size=(3, 6, 1))
    noise = 0.1 * rng.normal(size=(4, 6, 1))
    rollouts = _rollouts()
    assert {type(r).__name__ for r in rollouts} >= {"CompiledRollout", "SteppedRollout"}
    for rollout in rollouts:
        positional = rollout(x0, params, blocks, noise)
        keyword = rollout(x0=x0, params=params, blocks=blocks, noise=noise)
        np.testing.assert_array_equal(keyword, positional)
        record = rollout.trajectories(x0=x0, params=params, blocks=blocks, noise=noise)
        np.testing.assert_array_equal(record.costs, positional)
        costs, _ = rollout.costs_and_violations(x0=x0, params=params, blocks=blocks, noise=noise)
        np.testing.assert_array_equal(costs, positional)
    # The implementations agree with one another (to rounding).
    reference = rollouts[0](x0, params, blocks, noise)
    for rollout in rollouts[1:]:
        np.testing.assert_allclose(rollout(x0, params, blocks, noise), reference, rtol=1e-9)


def test_a_rollout_names_blocks_when_they_are_wrong() -> None:
    for rollout in _rollouts():
        with pytest.raises(ShapeError, match=r"^blocks must have"):
            rollout(np.zeros((4, 2)), None, np.zeros((3, 5, 1)))


# -- 7. pendulum_network touches no global random state ----------------------


def test_pendulum_network_leaves_the_global_torch_state_alone(monkeypatch) -> None:
    torch = pytest.importorskip("torch")
    from rs3kit.experiments import pendulum_network

    def refuse(*args, **kwargs):
        raise AssertionError("pendulum_network seeded a global torch generator")

    # torch.manual_seed seeds every CUDA device too (lazily, without a GPU):
    # no global seeding at all, on any device.
    for owner, name in [
        (torch, "manual_seed"),
        (torch.random, "manual_seed"),
        (torch.cuda, "manual_seed_all"),
        (torch.cuda, "manual_seed"),
        (torch.random, "set_rng_state"),
    ]:
        monkeypatch.setattr(owner, name, refuse)
    before = torch.random.get_rng_state().clone()
    network = pendulum_network(16, seed=5)
    assert torch.equal(torch.random.get_rng_state(), before)
    again = pendulum_network(16, seed=5)
    other = pendulum_network(16, seed=6)
    pairs = list(zip(network.parameters(), again.parameters(), strict=True))
    assert all(torch.equal(a, b) for a, b in pairs)
    assert not all(
        torch.equal(a, b) for a, b in zip(network.parameters(), other.parameters(), strict=True)
    )
    monkeypatch.undo()
    # The same weights as torch's default initialisation after manual_seed:
    # results computed before the fix are unchanged.
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(5)
        hidden, out = torch.nn.Linear(3, 16), torch.nn.Linear(16, 1)
    expected = [hidden.weight, hidden.bias, out.weight, out.bias]
    for ours, theirs in zip(network.parameters(), expected, strict=True):
        assert ours.dtype == torch.float64
        assert torch.equal(ours, theirs.double())


@pytest.mark.gpu
def test_pendulum_network_leaves_the_cuda_generators_alone() -> None:
    torch = pytest.importorskip("torch")
    if not torch.cuda.is_available():
        pytest.skip("needs a CUDA GPU")
    from rs3kit.experiments import pendulum_network

    before = [state.clone() for state in torch.cuda.get_rng_state_all()]
    pendulum_network(16, seed=5)
    after = torch.cuda.get_rng_state_all()
    assert all(torch.equal(a, b) for a, b in zip(before, after, strict=True))


# -- 8. search_step names the argument the caller passed ---------------------


def test_search_step_names_risk_when_it_has_the_wrong_length() -> None:
    distribution = Gaussian(np.zeros(2), np.ones(2))
    eta = np.zeros((4, 2))
    with pytest.raises(ShapeError, match=r"^risk must have shape \(4,\).*got \(3,\)"):
        search_step(distribution, eta, np.zeros(3), Exponential(1.0), 1.0)
    with pytest.raises(ShapeError, match=r"^risk must have shape \(4,\).*got \(4, 1\)"):
        search_step(distribution, eta, np.zeros((4, 1)), Exponential(1.0), 1.0)
    with pytest.raises(ValueError, match=r"^risk contains NaN"):
        search_step(distribution, eta, [0.0, 1.0, np.nan, 2.0], Exponential(1.0), 1.0)
    with pytest.raises(ShapeError, match=r"^eta must have shape \(\*, 2\)"):
        search_step(distribution, np.zeros((4, 3)), np.zeros(4), Exponential(1.0), 1.0)
    # Good input is unchanged: the exponential weights' mean (MPPI), by hand.
    eta = np.array([[-1.0, 0.0], [1.0, 2.0]])
    risk = np.array([0.0, np.log(3.0)])
    weights = np.exp(-risk) / np.exp(-risk).sum()
    moved = search_step(distribution, eta, risk, Exponential(1.0), 1.0)
    np.testing.assert_allclose(moved.mean, weights @ eta, rtol=1e-12)
