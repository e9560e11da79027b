"""Import every command module, each of which registers its command on :data:`~roadheader.cli.app.cli`."""

from . import coverage, dynamics, fk, ik, loads, machine, plan, simulate, view  # noqa: F401
