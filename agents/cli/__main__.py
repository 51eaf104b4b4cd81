"""``python -m agents.cli`` is ``riser-gym``."""

import sys

from agents.cli import main

sys.exit(main())
