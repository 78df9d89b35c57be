"""``python -m framework.testing [--kind KIND] [--name NAME] [pytest options]``."""

import sys

from framework.testing.cli import main

sys.exit(main())
