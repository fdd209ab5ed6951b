"""``python -m adpilot.cli`` (the same as ``python -m adpilot``)."""

import sys

from . import main

sys.exit(main())
