"""``python -m roadheader``: the same as the ``roadheader`` command."""

from .cli import main

main()
