"""How "q = first point of intersection" is found: the lecture's efficiency
techniques, each an intersector with the same two questions (first hit of
each ray; does anything block each feeler).

``make_intersector(name, groups)`` builds the one named by ``--accel``.
"""

from __future__ import annotations

from whitted.accel.brute_force import BruteForce
from whitted.errors import InputError

INTERSECTORS = {
    "none": BruteForce,  # every ray against every object
}


def make_intersector(name: str, groups):
    try:
        kind = INTERSECTORS[name]
    except KeyError:
        raise InputError(f"unknown acceleration structure {name!r}; choose from {', '.join(INTERSECTORS)}") from None
    return kind(groups)
