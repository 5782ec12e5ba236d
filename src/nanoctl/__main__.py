"""``python -m nanoctl``: the command line (see :mod:`nanoctl.cli`)."""
from nanoctl.cli.main import main

raise SystemExit(main())
