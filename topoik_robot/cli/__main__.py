"""``python -m topoik_robot.cli ...``: the same as ``topoik ...``."""

import sys

from . import main

sys.exit(main())
