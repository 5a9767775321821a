"""How a path is descended from a field: the eq. 9 step, the aids and the refinement switched on, as one value."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

DEFAULT_GUARD = 0.03
"""Default clearance margin of :class:`~fbnt_ompl.descent.descent.ClearanceGuard` in metres."""

DEFAULT_FOLLOW = 3
"""Default rounds of boundary following (:func:`~fbnt_ompl.descent.descent.follow_boundary`) for stalled 2D
descents."""


@dataclass(frozen=True)
class DescentOptions:
    """The planner's descent settings (the defaults are the planner's); :meth:`eq9` is the paper's descent alone."""

    step: float = 0.03
    """gamma of eq. 9: metres moved per descent step at unit speed."""
    tolerance: Optional[float] = None
    """The two ends have met when closer than this (metres); None: two steps."""
    max_steps: int = 1500
    """Descent step budget per query."""
    guard: Optional[float] = DEFAULT_GUARD
    """Clearance margin of the guard that keeps descent points out of the wall band (metres); None: off."""
    fallback: bool = True
    """Retry a stalled descent one-sided (only the start, then only the goal moves)."""
    follow: int = DEFAULT_FOLLOW
    """Rounds of boundary following for ends still stalled against an obstacle (2D, with the guard; 0: off)."""
    subgoals: bool = True
    """Chain short descents through the field's subgoal graph where the direct descent fails."""
    refine: bool = True
    """Refine each found path under the travel-time objective (:mod:`fbnt_ompl.descent.refine`: shortcuts and an
    elastic band on the map's TSDF speed; a path is only replaced by a faster one that passes the same check)."""

    @property
    def tol(self) -> float:
        """The meeting distance in metres (:attr:`tolerance`, or two steps)."""
        return float(self.tolerance) if self.tolerance is not None else 2 * self.step

    @classmethod
    def eq9(cls, step: float = 0.03, max_steps: int = 1500) -> "DescentOptions":
        """The bidirectional descent of eq. 9 alone: no guard, fallback, following or chains."""
        return cls(step=step, max_steps=max_steps, guard=None, fallback=False, follow=0, subgoals=False, refine=False)

    @classmethod
    def field_only(cls) -> "DescentOptions":
        """The planner's descent without subgoal chains or refinement (the field's own descent: guard, fallback,
        following)."""
        return cls(subgoals=False, refine=False)
