"""Progress of long commands on stderr (part of the CLI; library code only calls the callback).

On a terminal a bar (or a status line) is redrawn in place about once a second; on any other stderr
(a log file, CI) one line is written every ``CTEDESIGN_PROGRESS_INTERVAL_S`` seconds (default 10),
so a run of many minutes is never silent. ``--quiet`` turns both off, and so does
``CTEDESIGN_PROGRESS_INTERVAL_S=off`` (for scripts and tests whose output must not depend on the clock).

The callback accepts what the library reports: ``(done, total)``, ``(count,)`` or ``(text,)``.
"""

import os
import shutil
import sys
import threading
import time

import click

#: environment variable overriding the seconds between progress lines on a non-terminal stderr;
#: ``off`` turns progress off on any stderr
INTERVAL_ENV = "CTEDESIGN_PROGRESS_INTERVAL_S"
INTERVAL_OFF = "off"
DEFAULT_INTERVAL_S = 10.0
TERMINAL_REFRESH_S = 1.0
BAR_WIDTH = 24

quiet_option = click.option("--quiet", "-q", is_flag=True, help="No progress on stderr.")


def _interval_s() -> float | None:
    """Seconds between progress lines on a non-terminal stderr, None when progress is off."""
    text = os.environ.get(INTERVAL_ENV)
    if text is None:
        return DEFAULT_INTERVAL_S
    if text.strip().lower() == INTERVAL_OFF:
        return None
    try:
        value = float(text)
    except ValueError:
        raise click.UsageError(f"{INTERVAL_ENV}: a number of seconds or {INTERVAL_OFF!r}, got {text!r}") from None
    if not value > 0:
        raise click.UsageError(f"{INTERVAL_ENV}: must be positive, got {text!r} s")
    return value


def _elapsed(seconds: float) -> str:
    minutes, seconds = divmod(int(seconds), 60)
    return f"{minutes} min {seconds:02d} s" if minutes else f"{seconds} s"


class Progress:
    """Context manager giving the progress callback of one command (None when quiet).

    ``label`` names the command, ``unit`` what ``(done, total)`` counts (e.g. "runs").
    """

    def __init__(self, label: str, unit: str = "", quiet: bool = False):
        self.label, self.unit, self.quiet = label, unit, quiet
        self.terminal = sys.stderr.isatty()
        self.done = self.total = self.first = None
        self.text = ""
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.thread = None

    def __enter__(self):
        interval = _interval_s()
        if self.quiet or interval is None:
            return None
        self.interval = TERMINAL_REFRESH_S if self.terminal else interval
        self.start = time.monotonic()
        self.thread = threading.Thread(target=self._tick, name="ctedesign-progress", daemon=True)
        self.thread.start()
        return self

    def __call__(self, *args):
        with self.lock:
            if len(args) == 2:
                self.done, self.total = args
                if self.first is None:  # a resumed run starts part-way
                    self.first, self.first_time = self.done, time.monotonic()
            elif args and isinstance(args[0], str):
                self.text = args[0]
            elif args:
                self.done = args[0]
            if self.terminal:
                self._draw()

    def _status(self) -> str:
        parts = []
        now = time.monotonic()
        if self.done is not None and self.total:
            fraction = min(max(self.done / self.total, 0.0), 1.0)
            bar = f"[{'#' * round(fraction * BAR_WIDTH):<{BAR_WIDTH}}] " if self.terminal else ""
            parts.append(f"{bar}{self.done}/{self.total} {self.unit}".rstrip())
            if self.done > self.first and self.done < self.total:
                rate = (self.done - self.first) / max(now - self.first_time, 1e-9)
                parts.append(f"about {_elapsed((self.total - self.done) / rate)} left")
        elif self.done is not None:
            parts.append(f"{self.done} {self.unit}".rstrip())
        if self.text:
            parts.append(self.text)
        parts.append(f"{_elapsed(now - self.start)} elapsed")
        return f"{self.label}: " + ", ".join(parts)

    def _draw(self):
        line = self._status()
        width = max(20, shutil.get_terminal_size().columns - 1)
        click.echo("\r" + line[:width].ljust(width), err=True, nl=False)

    def _tick(self):
        while not self.stop.wait(self.interval):
            with self.lock:
                if self.terminal:
                    self._draw()
                else:
                    click.echo(self._status(), err=True)

    def __exit__(self, *exc):
        if self.thread is not None:
            self.stop.set()
            self.thread.join()
            if self.terminal:
                click.echo(err=True)
        return False
