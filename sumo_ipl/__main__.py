"""``python -m sumo_ipl``: the same as the ``sumo-ipl`` console script."""

import sys

from .cli import main

sys.exit(main())
