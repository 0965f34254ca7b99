"""``python -m analysis.compare``: the same as ``python -m analysis compare``."""

import sys

from analysis.compare import main

sys.exit(main())
