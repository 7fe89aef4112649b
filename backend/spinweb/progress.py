"""A progress bar on stderr for long CLI runs (no dependency; quiet when not a terminal)."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from typing import TextIO

BAR_WIDTH = 30  # characters of the bar
MIN_INTERVAL = 0.2  # seconds between redraws on a terminal
LOG_INTERVAL = 10.0  # seconds between lines when stderr is not a terminal


class ProgressBar:
    """``update(fraction, message)`` draws ``[#####.....]  42%  12 s, 16 s left  message``.

    On a terminal the line is redrawn in place; otherwise (a log, CI) a line is written at
    most every ``LOG_INTERVAL`` seconds. Thread-safe: the sizing search reports from workers.

    The time left is measured from the first report that shows progress, not from the
    start: the time before it holds the one-off costs (compiling or loading the numba
    kernels, building the model) that the rest of the run does not repeat. Until a second
    report has moved past the first, no time left is shown.
    """

    def __init__(
        self,
        label: str,
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.clock = clock
        self.t0 = clock()
        self._ref: tuple[float, float] | None = None  # (time, fraction) of the first progress
        self._last = -1e9
        self._lock = threading.Lock()
        self._shown = False

    def _observe(self, f: float, now: float) -> None:
        if self._ref is None and f > 0.0:
            self._ref = (now, f)

    def left(self, fraction: float) -> float | None:
        """Seconds left at ``fraction``, from the rate since the first progress; None while
        that rate is not known yet."""
        f = min(max(fraction, 0.0), 1.0)
        if self._ref is None or not 0.0 < f < 1.0:
            return None
        t_ref, f_ref = self._ref
        if f <= f_ref:
            return None
        return (self.clock() - t_ref) * (1.0 - f) / (f - f_ref)

    def text(self, fraction: float, message: str = "") -> str:
        """The line for ``fraction`` in [0, 1]."""
        f = min(max(fraction, 0.0), 1.0)
        done = round(f * BAR_WIDTH)
        elapsed = self.clock() - self.t0
        left = self.left(f)
        eta = f"{left:.0f} s left" if left is not None else ""
        bar = "#" * done + "." * (BAR_WIDTH - done)
        parts = [f"{self.label} [{bar}] {100 * f:3.0f}%", f"{elapsed:.0f} s"]
        if eta:
            parts.append(eta)
        if message:
            parts.append(message)
        return "  ".join(parts)

    def update(self, fraction: float, message: str = "") -> None:
        """Report progress (fraction in [0, 1])."""
        with self._lock:
            now = self.clock()
            self._observe(min(max(fraction, 0.0), 1.0), now)
            interval = MIN_INTERVAL if self.tty else LOG_INTERVAL
            if fraction < 1.0 and now - self._last < interval:
                return
            self._last = now
            line = self.text(fraction, message)
            if self.tty:
                self.stream.write("\r" + line + "\x1b[K")
            else:
                self.stream.write(line + "\n")
            self.stream.flush()
            self._shown = True

    def close(self) -> None:
        """End the bar's line."""
        with self._lock:
            if self._shown and self.tty:
                self.stream.write("\n")
                self.stream.flush()
