"""A plain-text progress bar on stderr for the bam commands: shown only on a terminal and when
the work takes longer than a second, so a log or a pipe gets the command's own lines only (an
error stays one line however slow the machine)."""

from __future__ import annotations

import sys
import time


class Progress:
    """``bar(fraction)`` redraws ``[#####-----]  40% label`` on stderr; :meth:`done` ends it.

    Nothing is drawn during the first ``delay_s`` seconds, so quick runs stay silent, and nothing
    at all when the stream is not a terminal."""

    def __init__(self, label: str, delay_s: float = 1.0, stream=None) -> None:
        self.label = label
        self.t0 = time.perf_counter()
        self.delay_s = delay_s
        self.stream = stream if stream is not None else sys.stderr
        self._last = -1
        self._drawn = False
        self._width = 0
        self._logged = -float("inf")
        isatty = getattr(self.stream, "isatty", None)
        self._tty = bool(isatty()) if callable(isatty) else False

    def __call__(self, fraction: float) -> None:
        elapsed = time.perf_counter() - self.t0
        if not self._tty or elapsed < self.delay_s:
            return
        pct = max(0, min(100, int(100 * fraction)))
        if pct == self._last:
            return
        self._last = pct
        bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
        self.stream.write(f"\r[{bar}] {pct:3d}% {self.label} {elapsed:5.1f} s")
        self.stream.flush()
        self._drawn = True

    def text(self, line: str, log_every_s: float = 10.0) -> None:
        """Show a free-form progress ``line``: on a terminal redrawn in place (at once); on a log
        or a pipe as a line of its own, at most every ``log_every_s`` seconds, so a long run's log
        says how far it got without a carriage return per second."""
        now = time.perf_counter()
        if self._tty:
            self.stream.write(f"\r{line:<{max(len(line), self._width)}}")
            self._width = len(line)
            self.stream.flush()
            self._drawn = True
        elif now - self._logged >= log_every_s:
            self.stream.write(line + "\n")
            self.stream.flush()
            self._logged = now

    def finish(self, line: str) -> None:
        """The last ``line`` of the run, always shown, ending the redrawn one."""
        if self._tty:
            self.stream.write(f"\r{line:<{max(len(line), self._width)}}\n")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
        self._drawn = False
        self._width = 0
        self._logged = -float("inf")

    def done(self) -> None:
        """Finish the line (only if something was drawn)."""
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
