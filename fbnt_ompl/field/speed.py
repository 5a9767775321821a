"""Target speed model S*(q) of FB-NTFields (paper Sec. III-E, TSDF equation), shared with the FMM baseline.

``TSDF = s_const / d_max * clip(d_obs - r, d_min, d_max)`` and ``S* = TSDF^2 (2 - TSDF)^2``,
with ``d_obs`` the signed distance to obstacles in metres and ``r`` the robot radius, so the clipped quantity is the
clearance of the robot surface. With ``s_const = 1`` the free-space speed is 1.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING, Union

import numpy as np

from fbnt_ompl.field.config import SpeedConfig

if TYPE_CHECKING:
    import torch

Array = Union[np.ndarray, "torch.Tensor"]


def tsdf(d_obs: Array, robot_radius: float, cfg: SpeedConfig) -> Array:
    """Truncated, scaled clearance (dimensionless) for distances ``d_obs`` in metres (numpy or torch)."""
    clear = d_obs - robot_radius
    torch = sys.modules.get("torch")  # a tensor means torch is loaded; planning runs without it
    if torch is not None and isinstance(clear, torch.Tensor):
        c = torch.clamp(clear, cfg.d_min, cfg.d_max)
    else:
        c = np.clip(np.asarray(clear, dtype=float), cfg.d_min, cfg.d_max)
    return cfg.s_const / cfg.d_max * c


def target_speed(d_obs: Array, robot_radius: float, cfg: SpeedConfig) -> Array:
    """S* = TSDF^2 (2 - TSDF)^2 (paper Sec. III-E) for distances ``d_obs`` in metres; same type and shape as the input."""
    t = tsdf(d_obs, robot_radius, cfg)
    return t**2 * (2 - t) ** 2


def speed_floor(cfg: SpeedConfig) -> float:
    """The smallest target speed (clearance at or below ``d_min``)."""
    return float(target_speed(np.array([cfg.d_min]), 0.0, cfg)[0])


def free_speed(cfg: SpeedConfig) -> float:
    """The target speed in free space (clearance at or above ``d_max``)."""
    return float(target_speed(np.array([cfg.d_max]), 0.0, cfg)[0])


def max_speed(cfg: SpeedConfig) -> float:
    """The largest target speed over all clearances (1 at TSDF = 1 when s_const >= 1, else the free speed)."""
    return 1.0 if cfg.s_const >= 1 else free_speed(cfg)


def motion_time_args(world, robot_radius: float, cfg: SpeedConfig) -> tuple:
    """What :func:`fbnt_ompl.core.sdf.motion_time_batch` takes after ``step``: the world's grid
    (:func:`~fbnt_ompl.core.sdf.world_grid`) and the TSDF constants of ``cfg`` for a robot of ``robot_radius``."""
    from fbnt_ompl.core.sdf import world_grid

    return (*world_grid(world), float(robot_radius), cfg.d_min, cfg.d_max, cfg.s_const)


@dataclass(frozen=True)
class TravelTime:
    """Travel time under S* of straight motions and polylines: the integral of ds / S*(q), cut at the validator's
    resolution, trapezoid rule (compiled: :func:`fbnt_ompl.core.sdf.motion_time_batch`, the twin of
    :func:`motion_time`). The one travel-time integral of the evaluation, the OMPL objectives, the training's sight
    lines and path bounds, and the refinement (build with :meth:`of`)."""

    args: tuple
    """The compiled kernel's grid and TSDF arguments (:func:`motion_time_args`)."""
    step: float
    """Integration step in metres (the validator's resolution, :func:`fbnt_ompl.core.collision.motion_resolution`)."""

    @classmethod
    def of(cls, world, robot_radius: float, cfg: SpeedConfig, grid=None) -> "TravelTime":
        """The integral for a robot of ``robot_radius`` metres in ``world`` under ``cfg``; S* from the signed distance
        of ``grid`` (default: the world's own grid; the refinement takes the planning grid its clearance checks
        use), the step from the world."""
        from fbnt_ompl.core.collision import motion_resolution

        return cls(motion_time_args(world if grid is None else grid, robot_radius, cfg),
                   motion_resolution(world, robot_radius))

    def segments(self, a: np.ndarray, b: np.ndarray, caps: np.ndarray | None = None) -> np.ndarray:
        """Seconds of the motions ``a[i] -> b[i]`` (``[n, d]`` each, metres) -> ``[n]``; each stops counting once it
        reaches its cap ``caps[i]`` (default: none)."""
        from fbnt_ompl.core.sdf import motion_time_batch

        a, b = np.ascontiguousarray(a, float), np.ascontiguousarray(b, float)
        caps = np.full(len(a), np.inf) if caps is None else np.ascontiguousarray(caps, float)
        return motion_time_batch(a, b, caps, self.step, *self.args)

    def path(self, path: np.ndarray) -> float:
        """Seconds to travel the polyline ``path [n, d]``; ``inf`` for an empty path, 0 for a point."""
        path = np.asarray(path, float)
        if len(path) == 0:
            return float("inf")
        if len(path) == 1:
            return 0.0
        return float(self.segments(path[:-1], path[1:]).sum())


def motion_time(world, robot_radius: float, cfg: SpeedConfig, a: np.ndarray, b: np.ndarray, step: float) -> float:
    """Travel time in seconds of the straight motion ``a -> b`` (metres) under S*: the integral of ds / S*(q).

    The motion is cut into pieces of at most ``step`` metres (the validator's resolution); each piece costs
    its length times the mean of 1/S* at its two ends (trapezoid rule), with S* from the world's
    interpolated signed distance. Never below ``|b - a| / max_speed(cfg)``, the Euclidean bound.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    length = float(np.linalg.norm(b - a))
    if length == 0.0:
        return 0.0
    n = max(1, int(np.ceil(length / step)))
    pts = a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a)  # [n + 1, d]
    inv = 1.0 / target_speed(world.distance(pts), robot_radius, cfg)  # [n + 1]
    return length / n * float(0.5 * (inv[0] + inv[-1]) + inv[1:-1].sum())
