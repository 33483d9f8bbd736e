"""``python -m problems.cli`` is the ``kneeocp`` console script."""

from problems.cli import main

raise SystemExit(main())
