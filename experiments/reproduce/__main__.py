"""``python -m experiments.reproduce``: see :mod:`experiments.reproduce.cli`."""

from .cli import main

raise SystemExit(main())
