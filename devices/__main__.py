"""``python -m devices``: the same as ``alex-device``."""

import sys

from .cli import main

sys.exit(main())
