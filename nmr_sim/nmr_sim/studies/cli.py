"""Command-line helpers shared by the batch commands (``sweep``, ``monte_carlo``)."""
from __future__ import annotations

import argparse
import sys
import time
from typing import Dict, List, Sequence

from nmr_msgs_util.errors import NmrError
from nmr_sim.batch import BATCH_LAWS
from nmr_sim.studies.distributed import MIN_CHUNK


class OneLineErrorParser(argparse.ArgumentParser):
    """argparse with a one-line error (and exit code 2) instead of usage + message."""

    def error(self, message):  # one line, not usage + message
        self.exit(2, f'{self.prog}: error: {message} (see --help)\n')


def add_batch_arguments(parser: argparse.ArgumentParser, controllers: Sequence[str], out: str,
                        outputs: str) -> None:
    """The options every batch command has: which laws (parsed to a list), where the results
    go, no plots (``outputs`` are then all it writes), no progress bar, and where the chunks of
    robots run (``--workers``, ``--scheduler``, ``--chunk-size``: ``nmr_sim.studies.distributed``)."""
    parser.add_argument('--controllers', default=','.join(controllers), type=_names,
                        help=f'comma-separated laws with a batch form ({", ".join(sorted(BATCH_LAWS))})')
    parser.add_argument('--out', default=out, help='output directory')
    parser.add_argument('--no-plots', action='store_true', help=f'{outputs} only')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')
    parser.add_argument('--workers', type=int, default=0, metavar='N',
                        help='run the chunks on a local dask cluster of N worker processes (0: this process)')
    parser.add_argument('--scheduler', default=None, metavar='ADDRESS',
                        help='run the chunks on the dask cluster at ADDRESS, e.g. tcp://10.0.0.5:8786')
    parser.add_argument('--chunk-size', type=int, default=0, metavar='ROBOTS',
                        help=f'robots per chunk (0: one chunk per worker, at least {MIN_CHUNK} robots each); '
                             'results do not depend on it')


def key_values(items: Sequence[str], what: str) -> Dict[str, object]:
    """'KEY=VALUE' options as a dict, numbers as floats, the rest as text; NmrError if malformed."""
    out: Dict[str, object] = {}
    for item in items or ():
        key, sep, value = item.partition('=')
        if not sep or not key:
            raise NmrError(f'{what} {item!r}: expected KEY=VALUE')
        try:
            out[key] = float(value)
        except ValueError:
            out[key] = value
    return out


def _names(text: str) -> List[str]:
    return [name.strip() for name in text.split(',') if name.strip()]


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
