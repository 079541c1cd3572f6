"""Test helpers on top of the independent reference (reference.py): shares no code with the library."""

from __future__ import annotations

import numpy as np

from reference import closest_approach


d_min_of = closest_approach
"""Closest approach from first principles: ``d_min_of(bearing_deg, distance, course1_deg, speed1, course2_deg, speed2)``."""


def pair_d_min(pair, **motion):
    """Closest approach of a Pair, optionally with some motion replaced."""
    p = {k: getattr(pair, k) for k in ("bearing_deg", "distance", "course1_deg", "speed1", "course2_deg", "speed2")}
    p.update(motion)
    return d_min_of(p["bearing_deg"], p["distance"], p["course1_deg"], p["speed1"], p["course2_deg"], p["speed2"])


def random_pairs(seed: int, n: int, dangerous: bool = True):
    """Seeded random encounters (d_min = 1), dangerous ones by rejection; a mix of speed regimes."""
    from deconflict_opt.encounter import Pair

    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        v1 = rng.uniform(0.2, 3.0)
        regime = rng.integers(4)
        v2 = [v1, rng.uniform(0.2, 3.0), v1 * rng.uniform(2, 8), v1 / rng.uniform(2, 8)][regime]
        p = Pair(rng.uniform(0, 360), rng.uniform(1.05, 6.0), rng.uniform(0, 360), v1,
                 rng.uniform(0, 360), v2, 1.0)
        if (pair_d_min(p) < 1.0) == dangerous:
            out.append(p)
    return out
