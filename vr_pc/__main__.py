"""``python -m vr_pc``: the same as ``vr-pc``."""

import sys

from .cli import main

sys.exit(main())
