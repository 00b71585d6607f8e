"""Progress of long loops: a tqdm bar on a terminal, log lines elsewhere.

When the stream (stderr by default) is a terminal, :class:`Progress` shows a
tqdm bar. When it is not (a pipe, a file, a CI log), a bar would be drawn
nowhere, so it writes one line instead at the first update, then at most
every ``interval`` seconds, and at the end::

    episodes: 3/10 done, 12 s elapsed, about 28 s left
"""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import IO, Any

__all__ = ["Progress"]


def _duration(seconds: float) -> str:
    """``42 s``, ``3 min 5 s`` or ``2 h 10 min``."""
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.0f} s"
    minutes, rest = divmod(round(seconds), 60)
    if minutes < 60:
        return f"{minutes} min {rest} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes} min"


class Progress:
    """Count done items out of ``total``; show it as a bar or as log lines.

    Parameters
    ----------
    total : int
        Items in all.
    desc : str
        What is counted (``"episodes"``).
    stream : file, optional
        Where to write (``sys.stderr`` by default, looked up when the
        progress starts).
    interval : float, default 5.0
        Seconds between two log lines when ``stream`` is no terminal.
    enabled : bool, default True
        ``False`` shows nothing (the library's default: only the command
        line asks for progress).
    unit : str, default "ep"
        The bar's unit.
    """

    def __init__(
        self,
        total: int,
        desc: str,
        *,
        stream: IO[str] | None = None,
        interval: float = 5.0,
        enabled: bool = True,
        unit: str = "ep",
    ) -> None:
        self.total = int(total)
        self.desc = desc
        self.stream = sys.stderr if stream is None else stream
        self.interval = float(interval)
        self.enabled = enabled
        self.done = 0
        self.postfix: dict[str, Any] = {}
        self._start = time.monotonic()
        self._last_line = -float("inf")
        self._shown = -1
        self._bar: Any = None
        isatty = getattr(self.stream, "isatty", None)
        if enabled and callable(isatty) and isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, desc=desc, unit=unit, file=self.stream)

    def __enter__(self) -> Progress:
        """Start counting.

        Returns
        -------
        Progress
            Itself.
        """
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Close the bar, or write the last line.

        Parameters
        ----------
        kind, error, traceback
            The exception leaving the block, if any.
        """
        self.close()

    def update(self, n: int = 1, **postfix: Any) -> None:
        """Count ``n`` more items done.

        Parameters
        ----------
        n : int, default 1
            Items just done.
        **postfix
            Counts shown beside the progress (``failed=1``).
        """
        self.done += n
        self.postfix.update(postfix)
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(n)
            if postfix:
                self._bar.set_postfix(**self.postfix)
            return
        now = time.monotonic()
        if now - self._last_line >= self.interval or self.done == 1:
            self._line(now)

    def _line(self, now: float) -> None:
        elapsed = now - self._start
        text = f"{self.desc}: {self.done}/{self.total} done, {_duration(elapsed)} elapsed"
        if 0 < self.done < self.total:
            text += f", about {_duration(elapsed * (self.total - self.done) / self.done)} left"
        extra = ", ".join(f"{key} {value}" for key, value in self.postfix.items())
        self.stream.write(text + (f" ({extra})" if extra else "") + "\n")
        self.stream.flush()
        self._last_line = now
        self._shown = self.done

    def close(self) -> None:
        """Close the bar, or write the final count if no line showed it yet."""
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self._shown != self.done:
            self._line(time.monotonic())
        self.enabled = False
