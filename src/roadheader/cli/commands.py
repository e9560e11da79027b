"""Import every command module, each of which registers its command on :data:`~roadheader.cli.app.cli`."""

from . import coverage, dynamics, fk, ik, loads, machine, plan, simulate, sweep, view  # noqa: F401
