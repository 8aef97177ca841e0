"""Command-line helpers shared by the batch commands (``sweep``, ``monte_carlo``)."""
from __future__ import annotations

import argparse
import sys
import time


class OneLineErrorParser(argparse.ArgumentParser):
    """argparse with a one-line error (and exit code 2) instead of usage + message."""

    def error(self, message):  # one line, not usage + message
        self.exit(2, f'{self.prog}: error: {message} (see --help)\n')


def progress_bar(label: str, enabled: bool):
    """A ``progress(k, n)`` callback drawing a bar with elapsed time on stderr (nothing if not enabled)."""
    started = time.monotonic()
    shown = [-1]

    def show(k: int, n: int) -> None:
        percent = int(100 * k / max(n, 1))
        if not enabled or (percent == shown[0] and k != n):
            return
        shown[0] = percent
        width = 30
        done = int(width * k / max(n, 1))
        sys.stderr.write(f'\r{label:<20} [{"#" * done}{"." * (width - done)}] {100 * k / max(n, 1):5.1f}% '
                         f'{time.monotonic() - started:5.1f} s')
        if k == n:
            sys.stderr.write('\n')
        sys.stderr.flush()
    return show
