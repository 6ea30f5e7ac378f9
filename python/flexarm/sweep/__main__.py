"""``python -m flexarm.sweep`` — see :func:`flexarm.sweep.cli.main`."""

import sys

from .cli import main

sys.exit(main())
