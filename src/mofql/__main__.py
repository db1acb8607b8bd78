"""``python -m mofql`` runs the command line."""

from mofql.cli import main

raise SystemExit(main())
