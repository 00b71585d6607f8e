"""Project-level promises: the README's commands, CI, the public API."""

import re
import subprocess
import sys
from importlib.util import find_spec
from pathlib import Path

import pytest

import rs3kit

ROOT = Path(__file__).resolve().parents[1]


def _readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```bash\n(.*?)```", text, re.DOTALL)
    assert block is not None, "README.md must open with a bash block"
    assert text.index("```bash") < text.index("\n\n", text.index("# rs3kit")) + 3
    return [line for line in block.group(1).splitlines() if line.strip()]


def test_readme_starts_with_exactly_two_commands() -> None:
    commands = _readme_commands()
    assert len(commands) == 2
    assert commands[0].endswith("rs3kit run")
    assert "pytest" in commands[1]
    assert "torch" not in " ".join(commands)


def _ci_commands() -> list[str]:
    """The command lines of .ci/run, comments and blank lines left out."""
    lines = (ROOT / ".ci" / "run").read_text().splitlines()
    return [line.strip() for line in lines if line.strip() and not line.lstrip().startswith("#")]


def test_ci_runs_the_readme_commands_verbatim_without_torch_then_what_needs_torch() -> None:
    """Stage 1: the README's commands in a fresh venv, torch absent; stage 2: pytest -m torch."""
    ci = _ci_commands()
    main_job, tests = _readme_commands()
    assert "set -euo pipefail" in ci
    fresh = ci.index("python3 -m venv --clear .venv")  # nothing preinstalled
    assert fresh < ci.index(main_job) < ci.index(tests)
    # set -e does not stop at a failure left of &&: each README line is followed by a check.
    for command in (main_job, tests):
        assert ci[ci.index(command) + 1] == "test $? -eq 0", command
    # Nothing before the test command installs anything: the environment is the user's.
    before = ci[fresh : ci.index(tests)]
    assert [line for line in before if "pip install" in line] == [main_job]
    installs = [i for i, line in enumerate(ci) if re.search(r"pip install .*\btorch\b", line)]
    assert len(installs) == 1, "torch is installed once, after the suite ran without it"
    assert installs[0] > ci.index(tests)
    assert ci.index("pytest -m torch") > installs[0]
    # Both documentation builds, warnings as errors: without torch before it is installed.
    builds = [i for i, line in enumerate(ci) if "sphinx-build -W " in line]
    assert len(builds) == 2
    assert builds[0] < installs[0] < builds[1]
    assert ci[builds[0]].startswith("RS3KIT_DOCS_NO_TUTORIALS=1 ")
    assert "RS3KIT_DOCS_NO_TUTORIALS" not in ci[builds[1]]


def test_ci_names_only_files_that_exist() -> None:
    # The build outputs that it removes (rm -rf ...) need not exist on a clean checkout.
    lines = (ROOT / ".ci" / "run").read_text().splitlines()
    text = "\n".join(line for line in lines if not line.lstrip().startswith("rm "))
    named = set(re.findall(r"\b(?:tests|docs|rs3kit|\.ci)/[\w/.]+\.(?:py|toml|rst|md)\b", text))
    named |= set(re.findall(r"\b\w+\.(?:py|toml|md)\b", text)) - {p.split("/")[-1] for p in named}
    for path in named:
        assert (ROOT / path).is_file(), f".ci/run names {path}, which does not exist"
    assert "tests/test_project.py" in named


def test_public_api_is_curated_and_importable() -> None:
    assert len(rs3kit.__all__) == len(set(rs3kit.__all__))
    for name in rs3kit.__all__:
        assert hasattr(rs3kit, name), name
    public = {name for name in vars(rs3kit) if not name.startswith("_")}
    # Subpackages are reachable as attributes; everything else is in __all__.
    modules = {name for name in public if type(getattr(rs3kit, name)).__name__ == "module"}
    assert public - modules <= set(rs3kit.__all__)
    assert (ROOT / "rs3kit" / "py.typed").exists()


def test_import_is_light() -> None:
    code = "import sys, rs3kit; print(any(m.split('.')[0] == 'torch' for m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"


def test_ci_installs_only_the_pinned_cpu_torch() -> None:
    """An open torch requirement would pull a multi-gigabyte CUDA build."""
    installs = [line for line in _ci_commands() if "pip install" in line]
    torch = [line for line in installs if re.search(r"\btorch\b", line)]
    assert torch, "CI must install torch to test what needs it"
    for line in torch:
        assert re.findall(r"\btorch\S*", line) == ["torch==2.13.0"], line


def _collect_torch(*paths: str) -> list[str]:
    """The test ids that ``pytest -m torch`` selects among ``paths`` (collected, not run)."""
    command = [sys.executable, "-m", "pytest", "--collect-only", "-q", "-m", "torch"]
    done = subprocess.run(
        [*command, "-p", "no:cacheprovider", *paths],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return [line for line in done.stdout.splitlines() if "::" in line]


def test_the_torch_marker_selects_what_needs_torch_and_only_that() -> None:
    """conftest.py's rule, the same with and without torch (stage 2 of .ci/run runs these)."""
    selected = _collect_torch(
        "tests/test_tutorials.py", "tests/policies/test_feedback.py", "rs3kit/policies"
    )
    # A tutorial with a torch part; the doctest that builds a network; tests of NeuralPolicy.
    assert "tests/test_tutorials.py::test_tutorial_runs_in_smoke_mode[05_policies]" in selected
    assert "rs3kit/policies/neural.py::rs3kit.policies.neural.NeuralPolicy" in selected
    feedback = [test for test in selected if test.startswith("tests/policies/test_feedback.py")]
    assert len(feedback) >= 4, feedback
    assert all("neural" in test for test in feedback), feedback
    # Not the tutorials without torch, nor the other policies' doctests.
    assert not [test for test in selected if "01_quickstart" in test or "linear_feedback" in test]


@pytest.mark.skipif(find_spec("torch") is not None, reason="checks conftest.py without torch")
def test_without_torch_a_test_that_skips_for_it_must_be_marked(tmp_path: Path) -> None:
    """Else pytest -m torch would never run it: conftest.py fails it and says so."""
    (tmp_path / "conftest.py").write_text((ROOT / "conftest.py").read_text())
    (tmp_path / "pytest.ini").write_text("[pytest]\nmarkers =\n    torch: needs torch\n")
    name = "tor" + "ch"  # not the word: conftest.py's rule marks tests that name it
    (tmp_path / "test_hidden.py").write_text(
        "import pytest\n\n"
        f"def _model():\n    pytest.importorskip({name!r})\n\n"
        "def test_unmarked():\n    _model()\n\n"
        f"@pytest.mark.{name}\ndef test_marked():\n    _model()\n"
    )
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-rA", "test_hidden.py"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 1, done.stdout
    assert "FAILED test_hidden.py::test_unmarked" in done.stdout
    assert "has no torch marker" in done.stdout
    assert "1 failed, 1 skipped" in done.stdout
