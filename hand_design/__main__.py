"""``python -m hand_design`` runs the command-line interface."""

from .cli import main

raise SystemExit(main())
