"""Target speed model S*(q) of FB-NTFields (paper Sec. III-E, TSDF equation), shared with the FMM baseline.

``TSDF = s_const / d_max * clip(d_obs - r, d_min, d_max)`` and ``S* = TSDF^2 (2 - TSDF)^2``,
with ``d_obs`` the signed distance to obstacles in metres and ``r`` the robot radius (plus the
optional ``SpeedConfig.margin``), so the clipped quantity is the clearance of the robot surface. With ``s_const = 1`` the free-space speed is 1.
"""

from __future__ import annotations

from typing import Union

import numpy as np
import torch

from fbnt_ompl.field.config import SpeedConfig

Array = Union[np.ndarray, torch.Tensor]


def tsdf(d_obs: Array, robot_radius: float, cfg: SpeedConfig) -> Array:
    """Truncated, scaled clearance (dimensionless) for distances ``d_obs`` in metres (numpy or torch)."""
    clear = d_obs - (robot_radius + cfg.margin)
    if isinstance(clear, torch.Tensor):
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
    return float(target_speed(np.array([cfg.d_min]), -cfg.margin, cfg)[0])


def free_speed(cfg: SpeedConfig) -> float:
    """The target speed in free space (clearance at or above ``d_max``)."""
    return float(target_speed(np.array([cfg.d_max]), -cfg.margin, cfg)[0])


def max_speed(cfg: SpeedConfig) -> float:
    """The largest target speed over all clearances (1 at TSDF = 1 when s_const >= 1, else the free speed)."""
    return 1.0 if cfg.s_const >= 1 else free_speed(cfg)
