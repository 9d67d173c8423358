"""Time laws: how a motion runs along its path, from rest to rest."""

from __future__ import annotations


def min_jerk(u: float) -> tuple[float, float, float]:
    """Minimum-jerk blend s(u) = 10u^3 - 15u^4 + 6u^5 of normalised time `u` (clamped to
    [0, 1]) and its first two derivatives in u [-]: zero rate and acceleration at both
    ends, so a segment starts and ends at rest."""
    u = min(max(u, 0.0), 1.0)
    u2 = u * u
    return (u2 * u * (10.0 - 15.0 * u + 6.0 * u2), 30.0 * u2 * (1.0 - u) ** 2,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))
