"""``python -m pushr``: the same entry point as the ``pushr`` console script."""

import sys

from pushr.cli.main import main

sys.exit(main())
