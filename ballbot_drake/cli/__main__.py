"""``python -m ballbot_drake.cli`` is the ``ballbot`` command too."""

import sys

from . import main

sys.exit(main())
