"""Units: SI throughout; these constants write the paper's examples in SI.

>>> 3 * NMI      # three nautical miles, in metres
5556.0
"""

from __future__ import annotations

NMI: float = 1852.0
"""One nautical mile in metres."""

KNOT: float = 1852.0 / 3600.0
"""One knot in metres per second."""

G0: float = 9.80665
"""Standard gravity in m/s^2."""

FOOT: float = 0.3048
"""One foot in metres (the altitudes of MIL-F-8785C's turbulence model)."""
