"""``python -m foilcosim.cli``: the console script (:func:`foilcosim.cli.console`)."""

from foilcosim.cli import console

console()
