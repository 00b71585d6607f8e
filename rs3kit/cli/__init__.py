"""The ``rs3kit`` command.

Every error ends the command with one line on stderr, ``rs3kit: error: ...``,
and a non-zero exit status (the same in ``rs3kit --help``):

- 0: done. Warnings (``rs3kit: warning: ...``, for instance records a report
  skipped) go to stderr and do not change the status.
- 2: the command cannot run as given, and nothing has run: a bad argument,
  or a file or folder it names that is missing, of the wrong kind,
  unreadable or invalid (``report`` of no folder, a broken ``--config`` or
  ``--settings`` file), or an output folder that cannot be used (a file in
  the way, an earlier output without ``--overwrite``).
- 1: a failure while running: an episode failed, a lost Dask scheduler, a
  missing optional dependency, a bug (the message says to rerun with
  ``--debug``).
- 130: interrupted (Ctrl-C).

``--debug`` shows the traceback instead of the one line.

The commands live in their own modules: :mod:`rs3kit.cli.run`,
:mod:`rs3kit.cli.reproduce` (with ``report``), :mod:`rs3kit.cli.tune` and
:mod:`rs3kit.cli.train` (the SDPG baseline);
:mod:`rs3kit.cli._common` holds the argument types and the output folders.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from rs3kit import __version__
from rs3kit.cli import reproduce, run, train, tune
from rs3kit.cli._common import Parser, UsageError, level, seed
from rs3kit.experiments.settings import DEFAULT_SETTINGS

__all__ = ["main"]

#: What each exit status of ``rs3kit`` means (also in ``rs3kit --help``).
_EXIT_STATUS = (
    "exit status: 0 done (warnings on stderr keep it 0); 2 the command cannot run as "
    "given, nothing ran: a bad argument, a file or folder it names that is missing, "
    "unreadable or invalid, or an output folder that cannot be used; 1 a failure while "
    "running (a failed episode, a lost scheduler, a missing optional dependency, a bug); "
    "130 interrupted. Errors are one line on stderr (--debug: the traceback)."
)


def _parser() -> argparse.ArgumentParser:
    """Build the argument parser.

    Returns
    -------
    argparse.ArgumentParser
        The parser of the ``rs3kit`` command.
    """
    description = "Risk-sensitive stochastic search (RS3) MPC."
    parser = Parser(prog="rs3kit", description=description, epilog=_EXIT_STATUS)
    parser.add_argument("--version", action="version", version=f"rs3kit {__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an error (for bug reports)"
    )
    commands = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    run.add_parser(commands)
    reproduce.add_parsers(commands)
    tune.add_parser(commands)
    train.add_parser(commands)
    demo = commands.add_parser(
        "demo",
        help="minimise the CVaR and the mean of (u - xi)^2, xi ~ Exponential(1)",
        description="RS3 on a static problem whose CVaR- and mean-optimal answers differ.",
    )
    demo.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    demo.add_argument("--gamma", type=level, default=0.9, help="CVaR level in [0, 1) (default 0.9)")
    for command in commands.choices.values():
        command.epilog = command.epilog or _EXIT_STATUS
    return parser


def _demo(args: argparse.Namespace) -> int:
    """The ``demo`` command."""
    from rs3kit.demo import run_demo

    results = run_demo(seed=args.seed, gamma=args.gamma)
    print("RS3 on J(u, xi) = (u - xi)^2, xi ~ Exponential(1), 4000 shared scenarios")
    print(f"{'risk measure':<18}{'RS3 answer':>12}{'grid optimum':>14}{'risk':>10}")
    for result in results:
        print(
            f"{result.risk!r:<18}{result.answer:>12.4f}"
            f"{result.reference:>14.4f}{result.risk_of_answer:>10.4f}"
        )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``rs3kit`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status.
    """
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return _dispatch(parser, args)
    except UsageError as error:
        if args.debug:
            raise
        sys.stderr.write(f"rs3kit: error: {error}\n")
        return 2
    except KeyboardInterrupt:
        if args.debug:
            raise
        sys.stderr.write("rs3kit: interrupted\n")
        return 130
    except Exception as error:
        if args.debug:
            raise
        lines = str(error).strip().splitlines()
        reason = lines[0] if lines else type(error).__name__
        if not isinstance(error, (OSError, ValueError, ImportError)):  # likely a bug
            reason += f" ({type(error).__name__}; rerun with --debug for the traceback)"
        sys.stderr.write(f"rs3kit: error: {reason}\n")
        return 1


def _subcommand(parser: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser:
    """The parser of one subcommand (``rs3kit reproduce``)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices[name]
    return parser


def _dispatch(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Run the chosen command; return its exit status."""
    if args.command == "run":
        return run.run(args)
    command = _subcommand(parser, args.command)  # its errors point to its own --help
    if args.command == "reproduce":
        reproduce.check(command, args)
        if args.experiment != "belief":
            args.settings = args.settings or DEFAULT_SETTINGS
        return reproduce.reproduce(args)
    if args.command == "report":
        return reproduce.report(args)
    if args.command == "tune":
        return tune.tune(command, args)
    if args.command == "train":
        return train.train(args)
    return _demo(args)


if __name__ == "__main__":
    sys.exit(main())
