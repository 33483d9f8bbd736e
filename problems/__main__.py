"""``python -m problems`` is the ``kneeocp`` console script."""

from problems.cli import main

raise SystemExit(main())
