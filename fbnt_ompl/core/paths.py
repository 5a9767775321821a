"""Polyline helpers in metres: densify, length, turning, Ramer-Douglas-Peucker simplification."""

from __future__ import annotations

import numpy as np
from numba import njit


def densify(path: np.ndarray, step: float) -> np.ndarray:
    """Points along the polyline ``[n, d]`` no more than ``step`` metres apart, ends included."""
    path = np.asarray(path, float)
    if len(path) < 2:
        return path
    seg = np.diff(path, axis=0)
    n = np.maximum(np.ceil(np.linalg.norm(seg, axis=1) / step).astype(int), 1)  # [n_seg]
    i = np.repeat(np.arange(len(seg)), n)  # [sum n] segment of each point
    t = (np.arange(len(i)) - np.repeat(np.cumsum(n) - n, n)) / n[i]  # [sum n]: 0, 1/k, ..., (k-1)/k per segment
    return np.vstack([path[i] + t[:, None] * seg[i], path[-1:]])


def path_length(path: np.ndarray) -> float:
    """Length in metres of a polyline ``[n, d]``."""
    path = np.asarray(path, float)
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0


def turning_angle(path: np.ndarray) -> float:
    """Sum of the angles between consecutive non-zero segments, in radians."""
    seg = np.diff(np.asarray(path, float), axis=0)
    seg = seg[np.linalg.norm(seg, axis=1) > 1e-12]
    if len(seg) < 2:
        return 0.0
    u = seg / np.linalg.norm(seg, axis=1, keepdims=True)
    return float(np.arccos(np.clip((u[1:] * u[:-1]).sum(axis=1), -1.0, 1.0)).sum())


def rdp(path: np.ndarray, tol: float) -> np.ndarray:
    """Ramer-Douglas-Peucker: drop waypoints so every original point stays within ``tol`` metres of the result."""
    path = np.ascontiguousarray(path, dtype=float)
    if len(path) <= 2:
        return path
    return path[rdp_mask(path, tol)]


def rdp_mask(path: np.ndarray, tol: float) -> np.ndarray:
    """``[n]`` bool: the waypoints of ``path [n, d]`` that :func:`rdp` keeps."""
    path = np.ascontiguousarray(path, dtype=float)
    return np.ones(len(path), bool) if len(path) <= 2 else _rdp_keep(path, float(tol))


@njit(cache=True)
def _rdp_keep(path, tol):
    """Mask of the waypoints RDP keeps (compiled: paths from the field's descent have thousands of points)."""
    n = path.shape[0]
    keep = np.zeros(n, np.bool_)
    keep[0] = True
    keep[n - 1] = True
    d = path.shape[1]
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        n2 = 0.0
        for c in range(d):
            n2 += (path[b, c] - path[a, c]) ** 2
        best, k = -1.0, -1
        for j in range(a + 1, b):  # scalar loops: no temporary arrays per point
            dot = 0.0
            for c in range(d):
                dot += (path[j, c] - path[a, c]) * (path[b, c] - path[a, c])
            t = min(max(dot / n2, 0.0), 1.0) if n2 > 0 else 0.0
            dev2 = 0.0
            for c in range(d):
                dev2 += (path[j, c] - path[a, c] - t * (path[b, c] - path[a, c])) ** 2
            if dev2 > best:
                best, k = dev2, j
        if best > tol * tol:
            keep[k] = True
            stack.append((a, k))
            stack.append((k, b))
    return keep
