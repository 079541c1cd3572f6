"""Independent references for the tests: written from the definitions, sharing no code with the library."""

from __future__ import annotations

import numpy as np


def d_min_of(bearing_deg, distance, course1_deg, speed1, course2_deg, speed2):
    """Closest approach from first principles (numpy, broadcasting)."""
    a, k1, k2 = (np.radians(np.asarray(x, dtype=float)) for x in (bearing_deg, course1_deg, course2_deg))
    rx, ry = distance * np.sin(a), distance * np.cos(a)
    ux = speed2 * np.sin(k2) - speed1 * np.sin(k1)
    uy = speed2 * np.cos(k2) - speed1 * np.cos(k1)
    uu = ux * ux + uy * uy
    safe_uu = np.where(uu > 0.0, uu, 1.0)
    t = np.where(uu > 0.0, np.maximum(0.0, -(rx * ux + ry * uy) / safe_uu), 0.0)
    return np.hypot(rx + ux * t, ry + uy * t)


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
