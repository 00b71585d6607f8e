"""Project-level promises: the README's commands, CI, the public API."""

import re
import subprocess
import sys
from pathlib import Path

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


def test_ci_runs_the_readme_test_command_verbatim() -> None:
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert _readme_commands()[1] in ci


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
    ci = (ROOT / ".ci" / "run").read_text()
    mentions = re.findall(r"torch\S*", ci)
    assert mentions, "CI must install torch to test NeuralPolicy"
    assert set(mentions) <= {"torch", "torch==2.13.0"}
    assert "pip install --quiet torch==2.13.0" in ci
