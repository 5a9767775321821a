"""How a path is descended from a field: the eq. 9 step, the aids and the refinement switched on, as one value.

:class:`DescentOptions` is declared once: the fbnt planner takes its fields as settings (and logs them), and
``fbnt-ompl plan`` makes its descent flags from the fields whose metadata names a ``flag`` (:func:`flag_overrides`
turns the parsed flags into settings).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Optional

DEFAULT_GUARD = 0.03
"""Default clearance margin of :class:`~fbnt_ompl.descent.descent.ClearanceGuard` in metres."""

DEFAULT_STRIDE = 8.0
"""Default :attr:`DescentOptions.stride` of the planner's descent (measured against 4 and 16: benchmarks/README.md,
"Query speed")."""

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
    stride: float = field(default=DEFAULT_STRIDE, metadata={
        "flag": "--stride", "metavar": "K", "at_least": 1.0, "at_most": 100.0,
        "help": "longest descent move as a multiple of eq. 9's, where the robot clearance allows (a move is at "
                f"most half the clearance; needs the guard; 1: eq. 9's moves; default {DEFAULT_STRIDE:g})"})
    """Most times the eq. 9 move that one descent step may take where the robot clearance allows (at most half
    the clearance at the moving end, with the guard; 1 = eq. 9's moves). Measured: benchmarks/README.md, "Query
    speed"."""
    guard: Optional[float] = field(default=DEFAULT_GUARD, metadata={
        "flag": "--guard", "metavar": "M", "at_most": 10.0,
        "help": f"robot clearance in metres the descent keeps (0 = off; default: FBNTPlanner's, {DEFAULT_GUARD:g})"})
    """Clearance margin of the guard that keeps descent points out of the wall band (metres); None: off."""
    fallback: bool = field(default=True, metadata={
        "flag": "--no-fallback", "help": "do not retry a stalled descent one-sided (start only, then goal only)"})
    """Retry a stalled descent one-sided (only the start, then only the goal moves)."""
    follow: int = field(default=DEFAULT_FOLLOW, metadata={
        "flag": "--no-follow", "help": "do not follow an obstacle's boundary from a stalled descent (2D)"})
    """Rounds of boundary following for ends still stalled against an obstacle (2D, with the guard; 0: off)."""
    subgoals: bool = field(default=True, metadata={
        "flag": "--no-subgoals",
        "help": "do not chain descents through the field's subgoal graph when the direct descent fails"})
    """Chain short descents through the field's subgoal graph where the direct descent fails."""
    refine: bool = field(default=True, metadata={
        "flag": "--no-refine",
        "help": "return the descent's path as found, not refined under the travel-time objective"})
    """Refine each found path under the travel-time objective (:mod:`fbnt_ompl.descent.refine`: shortcuts and an
    elastic band on the map's TSDF speed; a path is only replaced by a faster one that passes the same check)."""

    @property
    def tol(self) -> float:
        """The meeting distance in metres (:attr:`tolerance`, or two steps)."""
        return float(self.tolerance) if self.tolerance is not None else 2 * self.step

    @classmethod
    def eq9(cls, step: float = 0.03, max_steps: int = 1500) -> "DescentOptions":
        """The bidirectional descent of eq. 9 alone: no guard, fallback, following or chains."""
        return cls(step=step, max_steps=max_steps, guard=None, fallback=False, follow=0, subgoals=False, refine=False,
                   stride=1.0)

    @classmethod
    def field_only(cls) -> "DescentOptions":
        """The planner's descent without subgoal chains or refinement (the field's own descent: guard, fallback,
        following), with eq. 9's moves (stride 1), so that the figure measures the field as it always has."""
        return cls(subgoals=False, refine=False, stride=1.0)


DESCENT_SETTINGS = tuple(f.name for f in fields(DescentOptions))
"""The names of the descent settings, in their declared order (the fbnt planner's settings after its own)."""


def flag_dest(flag: str) -> str:
    """The attribute argparse stores ``flag``'s value under (``--no-follow`` -> ``no_follow``)."""
    return flag.lstrip("-").replace("-", "_")


def flag_overrides(parsed: dict) -> dict:
    """The settings of :class:`DescentOptions` that the command-line flags ask for: ``parsed`` maps a flag's
    :func:`flag_dest` to its parsed value (argparse's ``vars(args)``); a flag not given (None, or False for an
    off-switch) sets nothing. An off-switch ``--no-X`` turns its setting off (False, or 0 rounds); ``--guard 0``
    switches the guard off (None)."""
    out = {}
    for f in fields(DescentOptions):
        flag = f.metadata.get("flag")
        value = parsed.get(flag_dest(flag)) if flag else None
        if flag is None or value is None or value is False:
            continue
        if flag.startswith("--no-"):
            out[f.name] = 0 if type(f.default) is int else False
        else:
            out[f.name] = (value or None) if f.name == "guard" else value
    return out
