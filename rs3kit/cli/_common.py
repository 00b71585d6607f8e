"""What every command shares: one-line usage errors, argument types, output folders."""

from __future__ import annotations

import argparse
import math
import re
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import NoReturn

from rs3kit._validation import NOISE_MODELS
from rs3kit.experiments.settings import DEFAULT_SETTINGS, PACKAGED

#: The root of every command's default output folder.
OUTPUT_ROOT = Path("rs3kit-output")

#: What the ``warm ms`` columns of ``run`` and ``reproduce risk TASK`` measure.
WARM_STEP_NOTE = (
    "warm ms: the mean wall time of a controller step (its solve), each episode's "
    "first (cold) solve and the plant left out"
)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (and exit code 2)."""

    def error(self, message: str) -> NoReturn:
        """Print ``rs3kit: error: ...`` on one line and exit with status 2.

        Parameters
        ----------
        message : str
            What was wrong.
        """
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class UsageError(Exception):
    """A command cannot run as given (exit status 2).

    Its arguments are wrong, or the files and folders they name are: missing,
    of the wrong kind, unreadable, invalid, or an output folder that cannot
    be used. Failures once the work has started exit with status 1.
    """


def _parse(kind: type, text: str) -> float:
    """``int(text)`` or ``float(text)``, with argparse's one-line error."""
    try:
        return kind(text)
    except ValueError:
        noun = "an integer" if kind is int else "a number"
        message = f"must be {noun}, got {text!r}"
        raise argparse.ArgumentTypeError(message) from None


def positive_int(text: str) -> int:
    """An integer ``>= 1``."""
    value = int(_parse(int, text))
    if value < 1:
        message = f"must be a positive integer, got {text}"
        raise argparse.ArgumentTypeError(message)
    return value


def non_negative(text: str) -> float:
    """A finite number ``>= 0``."""
    value = _parse(float, text)
    if not (math.isfinite(value) and value >= 0):
        message = f"must be a finite non-negative number, got {text}"
        raise argparse.ArgumentTypeError(message)
    return value


def positive_float(text: str) -> float:
    """A finite number ``> 0``."""
    value = non_negative(text)
    if value == 0:
        message = f"must be positive, got {text!r}"
        raise argparse.ArgumentTypeError(message)
    return value


def level(text: str) -> float:
    """A risk level in ``[0, 1)``."""
    value = _parse(float, text)
    if not (math.isfinite(value) and 0.0 <= value < 1.0):
        message = f"must be a risk level in [0, 1), got {text}"
        raise argparse.ArgumentTypeError(message)
    return value


def non_negative_int(text: str) -> int:
    """An integer ``>= 0``."""
    value = int(_parse(int, text))
    if value < 0:
        message = f"must be a non-negative integer, got {text}"
        raise argparse.ArgumentTypeError(message)
    return value


def seed(text: str) -> int:
    """A seed: an integer ``>= 0``."""
    return non_negative_int(text)


def address(text: str) -> str:
    """A Dask scheduler's ``[PROTOCOL://]HOST:PORT``."""
    if not re.fullmatch(r"([a-z][a-z0-9+]*://)?(\[[0-9a-fA-F:.]+\]|[^\s:/\[\]]+):\d{1,5}", text):
        message = f"must be an address [PROTOCOL://]HOST:PORT (tcp://10.0.0.5:8786), got {text!r}"
        raise argparse.ArgumentTypeError(message)
    return text


def settings_source(text: str) -> str:
    """A packaged settings name or a file of valid settings (a bad one is a usage error)."""
    if text in PACKAGED:
        return text
    if not Path(text).is_file():
        message = f"{text!r} is neither packaged settings ({', '.join(PACKAGED)}) nor a file"
        raise argparse.ArgumentTypeError(message)
    from rs3kit.experiments.settings import load_settings

    try:
        load_settings(text)
    except (OSError, UnicodeDecodeError, ValueError) as error:
        lines = str(error).strip().splitlines()
        raise argparse.ArgumentTypeError(lines[0] if lines else repr(text)) from None
    return text


def storage(text: str) -> str:
    """An Optuna ``sqlite:///FILE`` whose folder exists."""
    prefix = "sqlite:///"
    if not text.startswith(prefix) or len(text) == len(prefix):
        message = f"must be sqlite:///FILE, got {text!r}"
        raise argparse.ArgumentTypeError(message)
    folder = Path(text.removeprefix(prefix)).parent
    if not folder.is_dir():
        message = f"the folder {folder} of {text!r} does not exist"
        raise argparse.ArgumentTypeError(message)
    return text


def setting_arguments(command: argparse.ArgumentParser) -> None:
    """Add the ``--settings`` and ``--noise-model`` options.

    Parameters
    ----------
    command : argparse.ArgumentParser
        The command's parser.
    """
    command.add_argument(
        "--settings",
        type=settings_source,
        default=None,
        metavar="NAME|FILE",
        help=f"controller settings: {' or '.join(PACKAGED)} (packaged) or a TOML file "
        f"(default {DEFAULT_SETTINGS})",
    )
    command.add_argument(
        "--noise-model",
        choices=NOISE_MODELS,
        default=None,
        help="where the plant's control noise enters: clipped, clip(u + w), or "
        "unclipped, clip(u) + w (default: the settings file's)",
    )


def prepare(out: Path) -> None:
    """Create the output folder and check that it takes files, before a long run.

    Parameters
    ----------
    out : pathlib.Path
        The folder.

    Raises
    ------
    UsageError
        If it cannot be created or written to (the message names it): a file
        in the way, no permission (status 2, nothing has run yet).
    """
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as error:
        reason = error.strerror or str(error)
        blocker = next((p for p in (out, *out.parents) if p.exists() and not p.is_dir()), None)
        if blocker is not None:
            reason = f"{blocker} is a file" + ("" if blocker == out else ", not a folder")
        message = f"cannot write to the output folder {out}: {reason}"
        raise UsageError(message) from error


#: The file that marks a folder as written by an rs3kit command (it holds the command).
MARKER = ".rs3kit-output"


def claim(out: Path, patterns: Iterable[str], *, what: str, overwrite: bool) -> None:
    """Make ``out`` ready for a command's files: refuse or clear an earlier output.

    A folder the command wrote before holds the marker file :data:`MARKER`
    naming the command; only then are its files (those matching
    ``patterns``) an earlier output, which ``overwrite`` removes. Files that
    match without the marker are someone else's: they are never removed.

    Parameters
    ----------
    out : pathlib.Path
        The output folder (created if missing).
    patterns : iterable of str
        Glob patterns of the files the command writes there.
    what : str
        The command, for the message and the marker (``"rs3kit run"``).
    overwrite : bool
        Remove an earlier output's files (only those) instead of refusing.

    Raises
    ------
    UsageError
        If ``out`` holds an earlier output and ``overwrite`` is false, files
        the command would replace that it did not write, or cannot be
        written to.
    """
    earlier = sorted({path for pattern in patterns for path in out.glob(pattern) if path.is_file()})
    marker = out / MARKER
    ours = marker.is_file() and marker.read_text().strip() == what
    names = ", ".join(sorted({path.name for path in earlier})[:3])
    more = ", ..." if len(earlier) > 3 else ""
    if earlier and not ours:
        message = (
            f"{out} holds files that {what} would replace ({names}{more}) but did not write; "
            "move them or choose another --out"
        )
        raise UsageError(message)
    if earlier and not overwrite:
        message = (
            f"{out} holds an earlier output of {what} ({len(earlier)} files: {names}{more}); "
            "pass --overwrite to replace it or choose another --out"
        )
        raise UsageError(message)
    prepare(out)
    for path in earlier:
        path.unlink()
    marker.write_text(what + "\n")


def plural(count: int, word: str) -> str:
    """``1 episode``, ``2 episodes``.

    Parameters
    ----------
    count : int
        How many.
    word : str
        The singular noun.

    Returns
    -------
    str
        The count and the noun.
    """
    return f"{count} {word}{'' if count == 1 else 's'}"


def listing(names: list[str], *, limit: int = 4) -> str:
    """``a.png, b.png`` or ``a.npz ... k.npz`` for long lists.

    Parameters
    ----------
    names : list of str
        File names, in order.
    limit : int, default 4
        Longer lists show their first and last names only.

    Returns
    -------
    str
        The names, joined.
    """
    if len(names) <= limit:
        return ", ".join(names)
    return f"{names[0]} ... {names[-1]}"
