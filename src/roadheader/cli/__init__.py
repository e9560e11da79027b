"""The ``roadheader`` command line: a thin shell over :mod:`roadheader.runs`, one module per command.

:func:`main` is the console entry point.  It installs the signal handling before anything heavy is imported
(so Ctrl-C while numba or matplotlib load is one ``error: interrupted`` line, and SIGTERM cleans up like
Ctrl-C), then runs the command: every error roadheader raises on purpose, and every usage error, is one
``error: ...`` line on stderr with exit status 2, and nothing is written.
"""

from __future__ import annotations

import signal
import sys


class Terminated(BaseException):
    """SIGTERM, raised where the program is, so that staged outputs are removed on the way out."""


def _terminate(signum, frame):
    raise Terminated()


def main(argv: list[str] | None = None) -> None:
    """Console entry point (``roadheader``, ``python -m roadheader``)."""
    signal.signal(signal.SIGTERM, _terminate)
    try:
        from .app import run

        status = run(argv)
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        status = 130
    except Terminated:
        sys.stderr.write("error: terminated\n")
        status = 143
    sys.exit(status)
