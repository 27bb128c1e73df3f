"""``python -m haptic_pc``: the same as the ``haptic-pc`` command."""

import sys

from .cli import main

sys.exit(main())
