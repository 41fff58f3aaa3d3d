"""``python -m caranx`` runs the command line."""

import sys

from caranx.cli import main

sys.exit(main())
