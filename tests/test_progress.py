"""Progress: a bar on a terminal, log lines elsewhere, nothing when disabled."""

import io

from rs3kit._progress import Progress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_lines_in_a_pipe_first_then_every_interval_then_the_end() -> None:
    stream = io.StringIO()
    with Progress(5, "episodes", stream=stream, interval=3600.0) as progress:
        for _ in range(5):
            progress.update(failed=0)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2  # the first update, then the final count
    assert lines[0].startswith("episodes: 1/5 done, 0 s elapsed, about ")
    assert lines[0].endswith("left (failed 0)")
    assert lines[1] == "episodes: 5/5 done, 0 s elapsed (failed 0)"


def test_a_zero_interval_writes_every_update_and_no_duplicate_at_the_end() -> None:
    stream = io.StringIO()
    with Progress(3, "steps", stream=stream, interval=0.0) as progress:
        for _ in range(3):
            progress.update()
    assert [line.split(",")[0] for line in stream.getvalue().splitlines()] == [
        "steps: 1/3 done",
        "steps: 2/3 done",
        "steps: 3/3 done",
    ]


def test_a_terminal_gets_a_bar_and_disabled_progress_writes_nothing() -> None:
    terminal = Terminal()
    with Progress(2, "episodes", stream=terminal) as progress:
        progress.update()
        progress.update()
    assert "\r" in terminal.getvalue()
    assert "2/2" in terminal.getvalue()
    quiet = io.StringIO()
    with Progress(2, "episodes", enabled=False, stream=quiet) as progress:
        progress.update()
    assert quiet.getvalue() == ""


def test_a_failing_loop_writes_its_last_line_before_the_error_leaves() -> None:
    stream = io.StringIO()
    try:
        with Progress(3, "episodes", stream=stream, interval=3600.0) as progress:
            progress.update()
            raise RuntimeError("episode 2 failed")
    except RuntimeError:
        written_at_the_error = stream.getvalue()
    assert written_at_the_error.splitlines()[-1].startswith("episodes: 1/3 done")
