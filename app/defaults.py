"""The defaults every arm of the app starts with, below both the live demo and the headless gain sweep.

:mod:`app.session` (the demo) and :mod:`app.sweep` (the gain map, which also runs without any session) both
read them from here, so that a sweep runs what the demo runs and neither package imports the other's.
"""

from __future__ import annotations

import math

DEFAULT_SPEED_LIMIT = 2 * math.pi
"""Joint speed limit of every arm the app runs, rad/s (one turn per second): pinv cannot fling its arm away,
and the plots show the speed each law commanded before the limit."""
