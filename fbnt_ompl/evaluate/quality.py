"""What a user's paths are worth against the time-optimal one, and the learned T against the optimum.

* :func:`path_time` - the travel time of a polyline under the TSDF speed S*: the integral of ds / S*, the cost the
  field's T estimates (seconds).
* :class:`Reference` - per query the optimal travel time (FMM arrival time at S* on the planning grid, the cells
  where the robot does not fit masked) and FMM's path down that time field, with its travel time, length and
  minimum clearance: FMM's path is what the FMM baseline planner returns, time-optimal on its grid.
* :func:`path_quality` - a set of paths against the reference: travel time / FMM path's (median, p90), length /
  geodesic (median), minimum clearance / FMM path's (median of each), over the queries both solved.
* :func:`bound_ratio` - T(start, goal) / optimal travel time on the queries (median, p95): below 1 is a lower
  bound, as an admissible heuristic must be.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fbnt_ompl.core.geodesic import (descend, descent_settings, geodesic_lengths, planning_problem, read_times,
                                     travel_time)
from fbnt_ompl.core.paths import path_length
from fbnt_ompl.core.validate import Validator
from fbnt_ompl.core.world import GridWorld
from fbnt_ompl.field.config import SpeedConfig
from fbnt_ompl.field.speed import TravelTime, target_speed


def path_time(world: GridWorld, robot_radius: float, speed: SpeedConfig, path: np.ndarray,
              travel: TravelTime | None = None) -> float:
    """Seconds to travel the polyline ``path [n, d]`` under S* (:class:`~fbnt_ompl.field.speed.TravelTime` of the
    world, radius and speed; ``travel``: that integral, made once for many paths); ``inf`` for an empty path."""
    return (travel or TravelTime.of(world, robot_radius, speed)).path(path)


@dataclass
class Reference:
    """The time-optimal figures of a set of queries (build with :meth:`build`); arrays are ``[n]``."""

    optimal_time: np.ndarray
    """FMM's arrival time at S* from the goal, read at the start (seconds; ``inf`` where not joined)."""
    geodesic: np.ndarray
    """Shortest length at unit speed (metres)."""
    fmm_time: np.ndarray
    """Travel time of FMM's path (:func:`path_time`; ``nan`` where FMM's descent did not reach the goal validly)."""
    fmm_length: np.ndarray
    """Length of FMM's path (metres)."""
    fmm_clearance: np.ndarray
    """Minimum clearance of FMM's path (metres, the validator's figure)."""

    @classmethod
    def build(cls, world: GridWorld, robot_radius: float, speed: SpeedConfig, queries: np.ndarray,
              validator: Validator | None = None, geodesic: np.ndarray | None = None) -> "Reference":
        """FMM at S* from each query's goal, its path from the start (judged by ``validator``), ``queries [n, 2d]``."""
        d = world.dim
        v = validator or Validator(world, robot_radius)
        n = len(queries)
        opt, t, length, clear = (np.full(n, np.nan) for _ in range(4))
        grid, s, blocked = planning_problem(world, robot_radius, lambda sd: target_speed(sd, robot_radius, speed))
        step, budget = descent_settings(grid)  # as the FMM baseline planner descends
        travel = TravelTime.of(world, robot_radius, speed)
        for i, q in enumerate(np.asarray(queries, float)):
            start, goal = q[:d], q[d:]
            times = travel_time(grid, goal, s, blocked)
            opt[i] = read_times(grid, times, start[None])[0]
            path, reached = descend(grid, times, start, goal, step, budget, lambda: False)
            verdict = v(path, start, goal)
            if reached and verdict.valid:
                t[i] = path_time(world, robot_radius, speed, path, travel)
                length[i], clear[i] = verdict.length, verdict.min_clearance
        if geodesic is None:
            geodesic = geodesic_lengths(world, robot_radius, queries[:, :d], queries[:, d:])
        return cls(opt, np.asarray(geodesic, float), t, length, clear)


def finite_quantile(x: np.ndarray, q: float) -> float | None:
    """Quantile ``q`` of the finite values of ``x``, or None when there are none."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(np.quantile(x, q)) if len(x) else None


def path_quality(world: GridWorld, robot_radius: float, speed: SpeedConfig, paths, ok: np.ndarray,
                 ref: Reference, validator: Validator | None = None) -> dict:
    """Paths ``[n]`` (validated success ``ok [n]``) against ``ref``: ratios per query where both solved, summarised.

    Returns ``queries`` (those compared), ``time_ratio`` (median, p90) against FMM's path, ``time_ratio_optimum``
    (median, p90) against the optimal time, ``length_ratio`` (median) against the geodesic, and ``clearance`` (the
    medians of the paths' and FMM's minimum clearance, metres, and their ratio); ``per_query`` the time ratios.
    """
    v = validator or Validator(world, robot_radius)
    ok = np.asarray(ok, bool)
    n = len(ok)
    t, length, clear = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    travel = TravelTime.of(world, robot_radius, speed)
    for i in np.flatnonzero(ok & np.isfinite(ref.fmm_time)):
        p = np.asarray(paths[i], float)
        t[i] = path_time(world, robot_radius, speed, p, travel)
        length[i] = path_length(p)
        clear[i] = v(p).min_clearance
    both = np.isfinite(t)
    ratio = t / ref.fmm_time  # [n]
    ratio_opt = t / ref.optimal_time
    length_ratio = length / np.maximum(ref.geodesic, 1e-9)
    own, fmm = finite_quantile(clear[both], 0.5), finite_quantile(ref.fmm_clearance[both], 0.5)
    return {"queries": int(both.sum()),
            "time_ratio": {"median": finite_quantile(ratio, 0.5), "p90": finite_quantile(ratio, 0.9)},
            "time_ratio_optimum": {"median": finite_quantile(ratio_opt, 0.5), "p90": finite_quantile(ratio_opt, 0.9)},
            "length_ratio": {"median": finite_quantile(length_ratio, 0.5)},
            "clearance": {"median_m": own, "fmm_median_m": fmm,
                          "ratio": own / fmm if own is not None and fmm else None},
            "per_query": [None if not np.isfinite(x) else round(float(x), 4) for x in ratio]}


def bound_ratio(times: np.ndarray, ref: Reference) -> dict:
    """``T / optimal travel time`` of the queries (``times [n]``: the field's T(start, goal)): median and p95."""
    r = np.asarray(times, float) / ref.optimal_time  # [n]
    keep = np.isfinite(r) & (ref.optimal_time > 0)
    return {"pairs": int(keep.sum()), "median": finite_quantile(r[keep], 0.5), "p95": finite_quantile(r[keep], 0.95)}
