"""A progress bar on stderr for long CLI runs (no dependency; quiet when not a terminal)."""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO

BAR_WIDTH = 30  # characters of the bar
MIN_INTERVAL = 0.2  # seconds between redraws on a terminal
LOG_INTERVAL = 10.0  # seconds between lines when stderr is not a terminal


class ProgressBar:
    """``update(fraction, message)`` draws ``[#####.....]  42%  12 s, 16 s left  message``.

    On a terminal the line is redrawn in place; otherwise (a log, CI) a line is written at
    most every ``LOG_INTERVAL`` seconds. Thread-safe: the sizing search reports from workers.
    """

    def __init__(self, label: str, stream: TextIO | None = None) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.monotonic()
        self._last = -1e9
        self._lock = threading.Lock()
        self._shown = False

    def text(self, fraction: float, message: str = "") -> str:
        """The line for ``fraction`` in [0, 1]."""
        f = min(max(fraction, 0.0), 1.0)
        done = round(f * BAR_WIDTH)
        elapsed = time.monotonic() - self.t0
        eta = f"{elapsed * (1 - f) / f:.0f} s left" if 0.0 < f < 1.0 else ""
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
            now = time.monotonic()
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
