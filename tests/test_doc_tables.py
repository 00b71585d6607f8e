"""The guide's measured tables are generated from committed results files, and agree with them.

``docs/guide/risk_results.inc`` comes from ``docs/guide/data/risk_results.json``
(the ``results.json`` of ``rs3kit reproduce risk all``), ``loop_speed.inc``
and ``loop_speed_figures.inc`` from ``docs/guide/data/loop_speed.json``
(``benchmarks/loop_speed.py --json``): each committed fragment must be the
rendering of its results file, the results files must be consistent, and the
figures the pages quote in their prose must be the results files' figures.
"""

from __future__ import annotations

import copy
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from rs3kit.experiments import doc_tables
from rs3kit.experiments.doc_tables import (
    check_risk_document,
    check_speed_document,
    fragments,
    machine_description,
    risk_document,
    risk_table,
    speed_figures,
    speed_table,
)
from rs3kit.experiments.risk_tasks import (
    RISK_METHODS,
    RISK_TASKS,
    RiskTaskResult,
    summarise_risk_result,
    task_settings,
)

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "guide"
RISK = json.loads((GUIDE / "data" / "risk_results.json").read_text())
SPEED = json.loads((GUIDE / "data" / "loop_speed.json").read_text())
MACHINE = {"cpu": "Test CPU", "cores": 2, "load": [0.5, 0.25, 0.0], "date": "2026-01-02T03:04:05Z"}


# -- the committed fragments against their results files --------------------------------


def test_every_committed_fragment_is_the_rendering_of_its_results_file() -> None:
    rendered = fragments(GUIDE)
    assert set(rendered) == {
        GUIDE / "risk_results.inc",
        GUIDE / "loop_speed.inc",
        GUIDE / "loop_speed_figures.inc",
    }
    for path, text in rendered.items():
        assert path.read_text() == text, (
            f"{path.name} differs from its results file: "
            "run python -m rs3kit.experiments.doc_tables render"
        )


def test_the_pages_include_the_fragments_instead_of_typing_them() -> None:
    matters = (GUIDE / "risk_matters.rst").read_text()
    loop = (GUIDE / "loop.rst").read_text()
    models = (GUIDE / "models.rst").read_text()
    assert ".. include:: risk_results.inc" in matters
    assert ".. include:: loop_speed.inc" in loop
    for page in (loop, models):
        assert ".. include:: loop_speed_figures.inc" in page
    # the stale figures of issue 31, typed by hand, are gone
    assert "0.070" not in loop
    assert "0.108" not in loop
    assert "20x" not in loop
    assert "20 times" not in models


def test_every_speed_figure_a_page_quotes_is_defined_by_the_fragment() -> None:
    defined = set(re.findall(r"^\.\. \|([^|]+)\| replace::", speed_figures(SPEED), re.M))
    for name in ("loop.rst", "models.rst"):
        used = set(re.findall(r"\|(speed-[^|\s]+)\|", (GUIDE / name).read_text()))
        assert used, f"{name} quotes no generated speed figure"
        assert used <= defined, f"{name} quotes undefined figures {sorted(used - defined)}"


def test_the_committed_risk_results_are_those_of_the_current_tasks() -> None:
    check_risk_document(RISK)
    assert [t["task"]["name"] for t in RISK["tasks"]] == list(RISK_TASKS)
    for task in RISK["tasks"]:
        name = task["task"]["name"]
        # a task's settings changed since the run: the table is stale
        assert task["task"] == task_settings(RISK_TASKS[name]), name
        assert [m["method"] for m in task["methods"]] == list(RISK_METHODS)
        assert task["episodes"] == 200
        assert task["seed"] == 1000
    assert RISK["command"].startswith("rs3kit reproduce risk all")
    assert RISK["commit"]


def test_the_committed_speed_figures_name_their_machine_and_time_one_computation() -> None:
    check_speed_document(SPEED)
    machine = SPEED["machine"]
    assert machine["cpu"]
    assert machine["cores"] >= 1
    assert len(machine["load"]) == 3
    assert SPEED["benchmark"].startswith("python benchmarks/loop_speed.py")
    assert SPEED["sizes"] == {"N": 256, "M": 8, "T": 10}
    assert SPEED["max_cost_difference"] <= 1e-9


def test_what_loop_rst_says_of_the_speed_rows_holds_in_the_results_file() -> None:
    ms = {row["key"]: row["ms"] for row in SPEED["rows"] + SPEED["extras"]}
    # "a second thread costs more than it saves ... as the forced row shows"
    assert SPEED["threads"]["fused"] == 1
    assert ms["fused_2threads"] > ms["fused_1thread"]
    # "drawing the candidates ... in numpy costs more than that"
    assert ms["sample"] > ms["fused"]
    # "the CasADi path is slower ... so write act_batch in numpy"
    assert ms["stepped_symbolic_policy"] > ms["stepped_numpy_policy"]
    assert ms["stepped_symbolic_cost"] > ms["stepped_symbolic"]


# -- the prose of risk_matters.rst against the results --------------------------------------


def _summary(task: str, method: str) -> dict:
    (found,) = (t for t in RISK["tasks"] if t["task"]["name"] == task)
    (summary,) = (m for m in found["methods"] if m["method"] == method)
    return summary


def _percent(value: float) -> str:
    return f"{100 * value:.1f} %"


def _prose() -> str:
    """risk_matters.rst after its table, with the line breaks of paragraphs undone."""
    text = (GUIDE / "risk_matters.rst").read_text().split(".. include:: risk_results.inc", 1)[1]
    return re.sub(r"\s+", " ", text)


def _more(a: dict, b: dict) -> str:
    """How much higher ``a``'s mean cost is than ``b``'s, in percent, as the prose writes it."""
    return f"{100 * (a['mean'] / b['mean'] - 1):.1f} %"


def _signed(a: dict, b: dict) -> str:
    return f"{100 * (a['mean'] / b['mean'] - 1):+.1f} %"


def _fewer(a: dict, b: dict, key: str = "violation_rate") -> str:
    return f"{a[key] / b[key]:.1f}x"


def _detail(task: str, method: str) -> dict:
    return RISK["details"][task][method]


def _disc_counts(method: str) -> tuple[int, int]:
    """The quadrotor's episodes that hit the (upper, lower) disc."""
    (task,) = (t for t in RISK["tasks"] if t["task"]["name"] == "quadrotor")
    heights = [disc[1] for disc in task["task"]["discs"]]
    counts = list(_detail("quadrotor", method)["constraint_violations"].values())
    upper = int(np.argmax(heights))
    return counts[upper], counts[1 - upper]


def _prose_claims() -> list[str]:
    """The phrases of the prose that quote the results, rendered from the results file."""
    s = _summary
    methods = ("RS3", "RS3-P", "RS3-C", "RS3-S", "MPPI", "RS3-A", "MPPI-A")
    frec, fp, fc, fs, fm, fa, fma = (s("field", m) for m in methods)
    trec, tp, tc, ts, tm, ta, tma = (s("track", m) for m in methods)
    qrec, qp, qc, qs, qm, qa, qma = (s("quadrotor", m) for m in methods)
    fcem, ficem, tcem, ticem = (
        s("field", "CEM"),
        s("field", "iCEM"),
        s("track", "CEM"),
        s("track", "iCEM"),
    )
    worst = _detail("track", "RS3-P")
    worst_a = _detail("track", "RS3-A")
    upper, lower = _disc_counts("RS3-P")
    mppi_upper, mppi_lower = _disc_counts("MPPI")
    episodes = RISK["tasks"][0]["episodes"]

    def recommended(r: dict, m: dict, what: str) -> str:
        return (
            f"the recommended RS3 {what} in {_percent(r['violation_rate'])} of the episodes, "
            f"MPPI in {_percent(m['violation_rate'])}, at a mean cost {_signed(r, m)} "
            f"({r['mean']:.1f} against {m['mean']:.1f})"
        )

    def beliefs(a: dict, ma: dict) -> str:
        return (
            f"RS3-A in {_percent(a['violation_rate'])} at {a['mean']:.1f}, MPPI-A in "
            f"{_percent(ma['violation_rate'])} at {ma['mean']:.1f}"
        )

    return [
        recommended(frec, fm, "breaks a disc"),
        f"RS3-P in {_percent(fp['violation_rate'])} ({_fewer(fm, fp)} fewer than MPPI) at a "
        f"mean cost {_signed(fp, fm)}",
        f"RS3-C in {_percent(fc['violation_rate'])} ({_fewer(fm, fc)} fewer) at "
        f"{_signed(fc, fm)}",
        f"the lowest mean cost ({min(fcem['mean'], ficem['mean']):.0f})",
        beliefs(fa, fma),
        recommended(trec, tm, "touches a wall"),
        f"RS3-C in {_percent(tc['violation_rate'])} at a mean cost {_signed(tc, tm)} "
        f"({tc['mean']:.1f})",
        f"RS3-P alone touches a wall in {_percent(tp['violation_rate'])} "
        f"({_fewer(tm, tp)} fewer) but its mean is {_signed(tp, tm)}",
        f"one episode in {episodes} (seed {worst['worst_seed']}) costs "
        f"{worst['worst_cost']:.0f}",
        f"without it RS3-P's mean is {worst['mean_without_worst']:.1f} (its median "
        f"{worst['median']:.1f}, MPPI's {_detail('track', 'MPPI')['median']:.1f})",
        f"{_percent(ts['violation_rate'])} wall hits and the lowest mean ({ts['mean']:.1f}), "
        f"with a heavier tail (CVaR {ts['cvar']:.1f})",
        beliefs(ta, tma),
        f"RS3-A's costliest episode (seed {worst_a['worst_seed']}) costs "
        f"{worst_a['worst_cost']:.0f}",
        recommended(qrec, qm, "breaks a disc"),
        f"RS3-P breaks one more often than MPPI ({_percent(qp['violation_rate'])} against "
        f"{_percent(qm['violation_rate'])})",
        f"RS3-C ({_percent(qc['violation_rate'])})",
        f"{upper} of its {round(qp['violation_rate'] * episodes)} violating episodes hit the "
        "upper disc",
        f"lower-disc hits ({_percent(mppi_lower / episodes)} to {_percent(lower / episodes)} of "
        f"the episodes) for more upper-disc ones ({_percent(mppi_upper / episodes)} to "
        f"{_percent(upper / episodes)})",
        beliefs(qa, qma),
        f"{ficem['smoothness']:.3f} against {fcem['smoothness']:.3f} on the field "
        f"({_fewer(fcem, ficem, 'smoothness')}, mean {_signed(ficem, fcem)})",
        f"{ticem['smoothness']:.3f} against {tcem['smoothness']:.3f} on the track "
        f"({_fewer(tcem, ticem, 'smoothness')}, mean {_signed(ticem, tcem)})",
        f"RS3-S against RS3-P {fs['smoothness']:.3f} against {fp['smoothness']:.3f} on the "
        f"field ({_fewer(fp, fs, 'smoothness')}, mean {_signed(fs, fp)})",
        f"({qs['smoothness']:.3f} against {qp['smoothness']:.3f}",
    ]


def test_the_prose_describes_the_step_time_the_results_file_holds() -> None:
    (key,) = {_step(m) for t in RISK["tasks"] for m in t["methods"]}
    described = {
        "step_time_ms": "the mean wall time of a control step (the episode's wall time over its "
        "steps)",
        "warm_step_ms": "the mean warm step",
    }
    assert described[key] in _prose_before_table()


def _prose_before_table() -> str:
    text = (GUIDE / "risk_matters.rst").read_text().split(".. include:: risk_results.inc", 1)[0]
    return re.sub(r"\s+", " ", text)


@pytest.mark.parametrize("index", range(len(_prose_claims())))
def test_the_prose_quotes_the_results_file(index: int) -> None:
    claim = _prose_claims()[index]
    assert claim in _prose(), f"risk_matters.rst should say {claim!r} (from risk_results.json)"


# -- the risk table from episodes -------------------------------------------------------------


def _episodes(method: str, rng: np.random.Generator, episodes: int = 40) -> RiskTaskResult:
    return RiskTaskResult(
        task="field",
        method=method,
        costs=rng.lognormal(5.0, 0.3, size=episodes),
        violated=rng.random(episodes) < 0.3,
        succeeded=rng.random(episodes) < 0.8,
        smoothness=rng.uniform(0.2, 0.6, size=episodes),
        step_time=rng.uniform(0.005, 0.01, size=episodes),
        seeds=np.arange(1000, 1000 + episodes),
    )


def _write_results(root: Path, results: list[RiskTaskResult], name: str = "field") -> None:
    folder = root / name
    folder.mkdir(parents=True)
    document = {
        "task": task_settings(RISK_TASKS[name]),
        "episodes": len(results[0].costs),
        "seed": 1000,
        "methods": [summarise_risk_result(r) for r in results],
    }
    (folder / "results.json").write_text(json.dumps(document, indent=2))


def test_the_risk_table_shows_the_episodes_statistics(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    results = [_episodes(method, rng) for method in ("RS3", "MPPI")]
    _write_results(tmp_path, results)
    document = risk_document(
        tmp_path, command="rs3kit reproduce risk field", commit="c0ffee", machine=MACHINE
    )
    table = risk_table(document)
    rows = table.split("\n   * - ")[2:]
    assert len(rows) == 2
    for row, result in zip(rows, results, strict=True):
        cells = [c.strip() for c in row.split("\n     - ")]
        costs = np.sort(result.costs)
        worst = costs[-4:].mean()  # CVaR 0.9 of 40 episodes: the mean of the worst 4
        assert cells[0] == "field"
        assert cells[1] == result.method
        assert cells[2].startswith(f"{100 * result.violated.sum() / 40:.1f} % [")
        assert cells[3] == f"{100 * result.succeeded.sum() / 40:.1f} %"
        assert cells[4].startswith(f"{costs.sum() / 40:.1f} [")
        assert cells[5].startswith(f"{worst:.1f} [")
        assert cells[6] == f"{result.smoothness.sum() / 40:.3f}"
        assert cells[7] == f"{1e3 * result.step_time.sum() / 40:.1f}"
        low, high = (float(v) for v in re.findall(r"[\d.]+", cells[4])[1:])
        assert low < costs.mean() < high
    assert "seeds 1000-1039" in table.splitlines()[0]
    assert "Test CPU, 2 cores" in table.splitlines()[0]


def test_risk_document_names_a_missing_results_file(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"no TASK/results\.json"):
        risk_document(tmp_path, command="x", commit="c", machine=MACHINE)
    with pytest.raises(ValueError, match=r"track/results\.json"):
        risk_document(tmp_path, command="x", commit="c", machine=MACHINE, tasks=["track"])


def _broken(change) -> dict:
    document = copy.deepcopy(RISK)
    change(document)
    return document


def _first(document: dict) -> dict:
    return document["tasks"][0]["methods"][0]


def _step(summary: dict) -> str:
    return next(k for k in doc_tables.STEP_COLUMNS if k in summary)


BROKEN = {
    "rate above 1": (
        lambda d: _first(d).update(violation_rate=1.5, violation_rate_ci=[1.0, 2.0]),
        "not a fraction",
    ),
    "rate of no whole episode count": (
        lambda d: _first(d).update(success_rate=0.5012, success_rate_ci=[0.4, 0.6]),
        "not a fraction",
    ),
    "interval without its estimate": (
        lambda d: _first(d).update(mean_ci=[_first(d)["mean"] + 1, _first(d)["mean"] + 2]),
        "outside its interval",
    ),
    "VaR above CVaR": (
        lambda d: _first(d).update(var=_first(d)["cvar"] + 1, var_ci=[0, 1e9]),
        "VaR .* exceeds CVaR",
    ),
    "mean above CVaR": (
        lambda d: _first(d).update(mean=_first(d)["cvar"] + 1, mean_ci=[0, 1e9]),
        "mean .* exceeds CVaR",
    ),
    "negative step time": (
        lambda d: _first(d).update({_step(_first(d)): -1.0, _step(_first(d)) + "_ci": [-2, 0]}),
        "negative",
    ),
    "episodes of a method": (lambda d: _first(d).update(episodes=199), "199 episodes"),
    "episodes of a task": (lambda d: d["tasks"][1].update(episodes=100), "episodes"),
    "a method twice": (
        lambda d: d["tasks"][0]["methods"].append(copy.deepcopy(_first(d))),
        "appears twice",
    ),
    "missing statistic": (lambda d: _first(d).pop("cvar"), "cvar must be a number"),
    "missing interval": (lambda d: _first(d).pop("mean_ci"), r"mean_ci must be \[low, high\]"),
    "no step time": (lambda d: _first(d).pop(_step(_first(d))), "exactly one step time"),
    "worst episode and the rest miss the mean": (
        lambda d: d["details"]["field"]["RS3"].update(
            worst_cost=d["details"]["field"]["RS3"]["worst_cost"] + 1.0
        ),
        "miss the mean",
    ),
    "constraint counts above the violating episodes": (
        lambda d: d["details"]["field"]["MPPI"]["constraint_violations"].update(
            dict.fromkeys(d["details"]["field"]["MPPI"]["constraint_violations"], 201)
        ),
        "constraint counts",
    ),
    "worst seed outside the run": (
        lambda d: d["details"]["track"]["RS3"].update(worst_seed=999),
        "worst seed",
    ),
    "details of an unknown method": (
        lambda d: d["details"]["track"].update(RS4=d["details"]["track"]["RS3"]),
        "no such task and method",
    ),
    "no machine": (lambda d: d.pop("machine"), "machine"),
    "no cpu": (lambda d: d["machine"].update(cpu=""), "machine.cpu"),
    "no command": (lambda d: d.update(command=""), "command"),
    "another schema": (lambda d: d.update(schema=2), "schema"),
}


@pytest.mark.parametrize("case", list(BROKEN))
def test_check_risk_document_refuses_inconsistent_figures(case: str) -> None:
    change, match = BROKEN[case]
    with pytest.raises(ValueError, match=match):
        check_risk_document(_broken(change))


# -- the speed table -----------------------------------------------------------------------------


def test_speed_table_shows_times_and_ratios_to_the_first_row() -> None:
    document = {
        "schema": 1,
        "benchmark": "python benchmarks/loop_speed.py",
        "machine": MACHINE,
        "sizes": {"N": 256, "M": 8, "T": 10},
        "rows": [
            {"key": "fused", "label": "fused", "ms": 0.0731},
            {"key": "stepped", "label": "stepped", "ms": 0.95},
            {"key": "slow", "label": "slow", "ms": 12.34},
        ],
        "extras": [{"key": "step", "label": "step", "ms": 2.5}],
        "threads": {"fused": 1},
        "max_cost_difference": 1e-15,
    }
    check_speed_document(document)
    table = speed_table(document)
    assert "256 x 8 x 10" in table.splitlines()[0]
    assert "Test CPU, 2 cores, load average 0.50, 0.25, 0.00, 2026-01-02" in table
    cells = re.findall(r"^     - (.*)$", table, re.M)
    assert cells[2:] == ["0.0731", "1x", "0.950", "13x", "12.3", "169x"]
    figures = speed_figures(document)
    assert ".. |speed-stepped-ratio| replace:: 13x" in figures
    assert ".. |speed-slow-ms| replace:: 12.3" in figures
    assert ".. |speed-step-ms| replace:: 2.50" in figures
    assert ".. |speed-fused-threads| replace:: 1" in figures


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda d: d.update(max_cost_difference=1e-6), "did not time the same"),
        (lambda d: d["rows"][1].update(ms=0.0), "positive and finite"),
        (lambda d: d["rows"][1].update(key=d["rows"][0]["key"]), "unique key"),
        (lambda d: d["machine"].pop("date"), "machine.date"),
        (lambda d: d.update(sizes={"N": 256, "M": 8}), "sizes"),
        (lambda d: d.update(benchmark=""), "benchmark"),
    ],
)
def test_check_speed_document_refuses_broken_documents(change, match: str) -> None:
    document = copy.deepcopy(SPEED)
    change(document)
    with pytest.raises(ValueError, match=match):
        check_speed_document(document)


# -- the command -----------------------------------------------------------------------------------


def test_check_command_finds_a_stale_fragment_and_render_fixes_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    guide = tmp_path / "guide"
    shutil.copytree(GUIDE / "data", guide / "data")
    assert doc_tables.main(["--guide", str(guide), "check"]) == 1  # no fragments yet
    assert doc_tables.main(["--guide", str(guide), "render"]) == 0
    assert doc_tables.main(["--guide", str(guide), "check"]) == 0
    table = guide / "risk_results.inc"
    table.write_text(table.read_text().replace("     - RS3\n", "     - RS9\n", 1))
    capsys.readouterr()
    assert doc_tables.main(["--guide", str(guide), "check"]) == 1
    assert "risk_results.inc differs from its results file" in capsys.readouterr().err


def test_risk_command_collects_results_into_the_guide(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    _write_results(tmp_path / "risk", [_episodes(m, rng, episodes=20) for m in ("RS3", "CEM")])
    guide = tmp_path / "guide"
    status = doc_tables.main(
        [
            "--guide",
            str(guide),
            "risk",
            str(tmp_path / "risk"),
            "--command",
            "rs3kit x",
            "--commit",
            "abc",
            "--load",
            "idle",
        ]
    )
    assert status == 0
    written = json.loads((guide / "data" / "risk_results.json").read_text())
    assert written["commit"] == "abc"
    assert written["load"] == "idle"
    assert written["tasks"][0]["methods"][1]["method"] == "CEM"
    assert (guide / "risk_results.inc").read_text() == fragments(guide)[guide / "risk_results.inc"]


def test_a_broken_results_file_is_named_with_status_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    guide = tmp_path / "guide"
    (guide / "data").mkdir(parents=True)
    (guide / "data" / "risk_results.json").write_text(json.dumps(_broken(BROKEN["no cpu"][0])))
    assert doc_tables.main(["--guide", str(guide), "render"]) == 1
    err = capsys.readouterr().err
    assert "risk_results.json" in err
    assert "machine.cpu" in err
    assert "Traceback" not in err


def test_machine_description_names_the_cpu_cores_load_and_date() -> None:
    machine = machine_description()
    assert isinstance(machine["cpu"], str)
    assert machine["cpu"]
    assert machine["cores"] >= 1
    assert len(machine["load"]) == 3
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", machine["date"])
