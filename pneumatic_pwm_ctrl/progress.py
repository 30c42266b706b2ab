"""
Progress of long work on a terminal: one live line, at most once a second.

``Progress(label, total)`` shows a bar (rich's, when rich is installed; a plain line
rewritten in place otherwise) with the work done, a free text (simulated time,
real-time factor, the loop's health...) and the elapsed time.  It is quiet when the
stream is not a terminal (a log file, CI, a pipe) or when ``quiet``: a progress line
in a log is noise, and the results are printed anyway.  No rclpy, no numpy.
"""

import sys
import time

#: At most one refresh this often (s).
PERIOD = 1.0


class Progress:
    """A live progress line (see the module docstring); use as a context manager."""

    def __init__(self, label, total=None, unit='', quiet=False, stream=None):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = not quiet and _is_terminal(self.stream)
        self.label = label
        self.total = total
        self.unit = unit
        self.done = 0.0
        self.text = ''
        self.t0 = time.monotonic()
        self._last = 0.0
        self._rich = None
        self._task = None
        if self.enabled:
            try:
                from rich.console import Console
                from rich.progress import (BarColumn, Progress as RichProgress, TextColumn,
                                           TimeElapsedColumn)
            except ImportError:
                return
            columns = [TextColumn('[bold]{task.description}')]
            if total:
                columns += [BarColumn(), TextColumn('{task.percentage:>5.1f} %')]
            columns += [TextColumn('{task.fields[text]}'), TimeElapsedColumn()]
            self._rich = RichProgress(*columns, console=Console(file=self.stream),
                                      transient=False, auto_refresh=False)
            self._rich.start()
            self._task = self._rich.add_task(label, total=total, text='')

    def __enter__(self):
        """Start showing."""
        return self

    def __exit__(self, *exc):
        """Show the last state and stop."""
        self.close()

    def update(self, done=None, text=None, force=False):
        """Set the work done and the text; redraw if a PERIOD has passed (or ``force``)."""
        if done is not None:
            self.done = done
        if text is not None:
            self.text = text
        now = time.monotonic()
        if not self.enabled or (not force and now - self._last < PERIOD):
            return
        self._last = now
        if self._rich is not None:
            self._rich.update(self._task, completed=self.done, text=self.text)
            self._rich.refresh()
            return
        part = f' {100 * self.done / self.total:5.1f} %' if self.total else ''
        self.stream.write(f'\r[{self.label}]{part}  {self.text}  {now - self.t0:6.1f} s ')
        self.stream.flush()

    def close(self):
        """Draw the final state once and end the line."""
        if not self.enabled:
            return
        self.update(force=True)
        if self._rich is not None:
            self._rich.stop()
            self._rich = None
        else:
            self.stream.write('\n')
            self.stream.flush()
        self.enabled = False


def _is_terminal(stream):
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
