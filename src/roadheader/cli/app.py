"""The click group, the options several commands share, and the mapping of errors to one line and exit 2."""

from __future__ import annotations

import contextlib
import math
import os
import sys
from pathlib import Path

import click

from .. import __version__
from ..errors import RoadheaderError, RowError, one_line

PRESET = "paper-2016"
#: Runs with more rows than this show a progress bar.
PROGRESS_MIN_ROWS = 2_000_000


class FiniteFloat(click.ParamType):
    """A finite float, optionally > 0 (click's FloatRange lets NaN through: NaN compares false)."""

    name = "number"

    def __init__(self, positive: bool = False):
        self.positive = positive

    def convert(self, value, param, ctx):
        try:
            x = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number", param, ctx)
        if not math.isfinite(x) or (self.positive and x <= 0):
            self.fail(f"{value!r} must be a finite number{' > 0' if self.positive else ''}", param, ctx)
        return x


def warn(message: str) -> None:
    click.echo(f"warning: {one_line(message)}", err=True)


def echo(line: str) -> None:
    click.echo(line)


def in_row(exc: RowError, path: Path) -> RowError:
    """The row-level error located in the CSV it came from (rows from 1 after the header, and the line)."""
    return exc.relocated(f"{path}: row {exc.index + 1} (line {exc.index + 2}): ", exc.index)


def warn_bad_rows(path: Path, bad, issues, what: str) -> None:
    """With --keep-going: count the bad rows and show the first one's error."""
    if bad.any():
        first = min((err for _, err in issues), key=lambda err: err.index)
        warn(f"{path}: {int(bad.sum())} of {len(bad)} {what} (first: row {first.index + 1}: {first})")


@contextlib.contextmanager
def progress(n: int, label: str, show: bool):
    """A progress bar with ETA on stderr when ``show``; yields a function told of every n items done.  The bar
    appears with the first items done, so that a run that fails on its input prints its one error line only."""
    if not show:
        yield lambda k: None
        return
    bars = []

    def update(k: int) -> None:
        if not bars:
            bars.append(click.progressbar(length=n, label=label, file=sys.stderr, show_eta=True, show_percent=True))
            bars[0].__enter__()
        bars[0].update(k)
    try:
        yield update
    finally:
        if bars:
            bars[0].__exit__(None, None, None)


def threads_used(requested: int) -> int:
    """The threads the kernel uses for ``--threads N``, with a warning when fewer than asked."""
    from ..runs.simulate import effective_threads

    used = effective_threads(requested)
    if used < requested:
        warn(f"--threads {requested}: this machine gives the kernel {used} thread(s); using {used}")
    return used


machine_option = click.option("--machine", "-m", "machine_spec", default=PRESET, show_default=True,
                              help="Machine TOML file or preset.")
solver_option = click.option("--solver", type=click.Choice(("closed-form", "newton")), default="closed-form",
                             show_default=True, help="How the lift-cylinder loop is solved for theta2.")
speed_option = click.option("--with-speed", is_flag=True,
                            help="Add a column 'speed': the tip speed |v| (mm/s), the cutting speed.")
threads_option = click.option("--threads", type=click.IntRange(1), default=os.cpu_count() or 1, show_default=True,
                              help="Threads for the compiled kernel (at most the cores).")
format_option = click.option("--format", "fmt", type=click.Choice(("csv", "parquet")), default="csv",
                             show_default=True, help="Format of the large tables: CSV or Parquet.")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="roadheader")
def cli() -> None:
    """Kinematics, cutting loads and dynamics of horizontal-axis roadheaders (Bai, Ma, Ge 2016, as
    reconstructed in MODEL.md).

    Lengths mm, angles rad, time s; inertial frame at the slew axis O1, x forward, y up, z lateral.
    """


def _usage(exc: click.UsageError) -> str:
    message = exc.format_message().strip().rstrip(".")
    where = exc.ctx.command_path if exc.ctx is not None else "roadheader"
    return f"error: {one_line(message)} (see '{where} --help')"


def run(argv: list[str] | None = None) -> int:
    """Run the command line ``argv``; returns the exit status (module docstring of :mod:`roadheader.cli`)."""
    from . import commands  # noqa: F401 -- registers every command on the group

    try:
        status = cli.main(args=argv, prog_name="roadheader", standalone_mode=False)
    except click.exceptions.NoArgsIsHelpError as exc:
        click.echo(exc.ctx.get_help())
        return 0
    except click.UsageError as exc:
        click.echo(_usage(exc), err=True)
        return 2
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except click.Abort:
        click.echo("error: interrupted", err=True)
        return 130
    except RoadheaderError as exc:
        click.echo(f"error: {one_line(str(exc))}", err=True)
        return 2
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        click.echo(f"error: {one_line(where + (exc.strerror or str(exc)))}", err=True)
        return 2
    return status if isinstance(status, int) else 0
