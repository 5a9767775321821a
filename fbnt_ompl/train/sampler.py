"""Training data: seeded start/goal pairs and their target speeds (paper Sec. III-E).

Points are drawn over the kept subdomains (the region where the embedding is defined) in three
groups: a ``near_fraction`` from the band of robot clearance ``d_obs - r`` in
``[-0.05, d_max + 0.2]`` metres (where the speed changes), an ``inside_fraction`` inside obstacles,
and the rest anywhere outside obstacles. Goals are local (start + random direction x
U(0, ``local_extent``)) for a ``local_fraction`` of the pairs and independent points otherwise, so
the field sees both short and map-wide pairs. The only data is points and ``world.distance``; the
target speed uses the clearance, so only points where the robot fits get the free-space speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.field.decomposition import Decomposition
from fbnt_ompl.field.speed import target_speed
from fbnt_ompl.core.world import GridWorld


@dataclass
class PairBatch:
    """Start/goal pairs with target speeds, as tensors."""

    qs: torch.Tensor
    """Starts in metres, ``[N, d]``."""
    qg: torch.Tensor
    """Goals in metres, ``[N, d]``."""
    ss: torch.Tensor
    """Target speed S* at the starts, ``[N]``."""
    sg: torch.Tensor
    """Target speed S* at the goals, ``[N]``."""
    sight: torch.Tensor | None = None
    """Travel time under S* of the straight segment start -> goal where the robot can travel it, else ``inf``,
    ``[N]`` (:func:`sight_line_times`; only when a term needs ``sight``)."""
    ns: torch.Tensor | None = None
    """Unit vectors away from the nearest obstacle at the starts (gradient of the signed distance), ``[N, d]``
    (only when a term needs ``normals``)."""
    ng: torch.Tensor | None = None
    """The same at the goals, ``[N, d]``."""

    def __len__(self) -> int:
        return len(self.qs)

    def subset(self, idx: torch.Tensor) -> "PairBatch":
        pick = lambda x: None if x is None else x[idx]  # noqa: E731
        return PairBatch(self.qs[idx], self.qg[idx], self.ss[idx], self.sg[idx], pick(self.sight), pick(self.ns),
                         pick(self.ng))


def wall_normals(world: GridWorld, x: np.ndarray) -> np.ndarray:
    """Unit vectors ``[n, d]`` away from the nearest obstacle at points ``x [n, d]``: the normalised gradient of
    the world's interpolated signed distance (compiled: :func:`~fbnt_ompl.core.sdf.clearance_batch`); zero where
    that gradient vanishes."""
    from fbnt_ompl.core.sdf import clearance_batch, world_grid

    _, g = clearance_batch(np.ascontiguousarray(x, float), *world_grid(world))  # [n, d]
    norm = np.linalg.norm(g, axis=1, keepdims=True)
    return np.where(norm > 1e-9, g / np.maximum(norm, 1e-9), 0.0)


def sight_line_times(world: GridWorld, robot_radius: float, cfg: FieldConfig, qs: np.ndarray, qg: np.ndarray
                     ) -> np.ndarray:
    """Seconds under S* of each straight segment ``qs[i] -> qg[i]`` (``[n, d]``) along which the robot's clearance
    stays >= 0 at the validator's resolution, ``inf`` for the others -> ``[n]`` (compiled:
    :func:`~fbnt_ompl.core.sdf.segment_clear_batch`, :func:`~fbnt_ompl.core.sdf.motion_time_batch`)."""
    from fbnt_ompl.core.sdf import segment_clear_batch, world_grid
    from fbnt_ompl.field.speed import TravelTime

    a, b = np.ascontiguousarray(qs, float), np.ascontiguousarray(qg, float)
    travel = TravelTime.of(world, robot_radius, cfg.speed)
    free = segment_clear_batch(a, b, travel.step, float(robot_radius), *world_grid(world))  # [n]
    out = np.full(len(a), np.inf)
    if free.any():
        out[free] = travel.segments(a[free], b[free])
    return out


class PairSampler:
    """Seeded sampler of training pairs for one world, decomposition and config."""

    def __init__(self, world: GridWorld, dec: Decomposition, cfg: FieldConfig, seed: int = 0):
        self.world, self.dec, self.cfg = world, dec, cfg
        self.rng = np.random.default_rng(seed)
        self.r = cfg.robot_radius

    def _uniform(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Covered uniform points ``[m, d]`` (m <= n) and their signed distances ``[m]``."""
        x = self.dec.lo + self.rng.uniform(size=(n, self.dec.dim)) * (self.dec.hi - self.dec.lo)
        x = x[self.dec.covers(x) & self.world.in_bounds(x)]
        return x, self.world.distance(x)

    def points(self, n: int) -> np.ndarray:
        """``n`` points ``[n, d]`` mixing near-obstacle, inside-obstacle and free-space groups."""
        tc = self.cfg.train
        want = {"near": int(round(tc.near_fraction * n)), "inside": int(round(tc.inside_fraction * n))}
        want["free"] = n - want["near"] - want["inside"]
        got: dict[str, list] = {k: [] for k in want}
        have = {k: 0 for k in want}
        for _ in range(200):
            if all(have[k] >= want[k] for k in want):
                break
            x, d = self._uniform(max(4 * n, 1024))
            clear = d - self.r
            masks = {"near": (clear >= -0.05) & (clear <= self.cfg.speed.d_max + 0.2) & (d >= 0),
                     "inside": d < 0, "free": d >= 0}
            for k, m in masks.items():
                if have[k] < want[k]:
                    pick = x[m][: want[k] - have[k]]
                    got[k].append(pick)
                    have[k] += len(pick)
        else:
            if have["free"] < want["free"]:
                raise InputError(f"map '{self.world.name}': could not sample free points for training")
        parts = [np.concatenate(v) for v in got.values() if v]
        x = np.concatenate(parts)
        if len(x) < n:  # e.g. a map without obstacles has no 'inside'/'near' points: top up with free points
            x = np.concatenate([x, self.points_free(n - len(x))])
        return x[self.rng.permutation(len(x))][:n]

    def points_free(self, n: int) -> np.ndarray:
        """``n`` covered points outside obstacles."""
        out, have = [], 0
        for _ in range(200):
            x, d = self._uniform(max(2 * n, 256))
            x = x[d >= 0]
            out.append(x)
            have += len(x)
            if have >= n:
                return np.concatenate(out)[:n]
        raise InputError(f"map '{self.world.name}': could not sample free points for training")

    def pairs(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``n`` start/goal pairs ``[n, d]`` each (local and global)."""
        tc = self.cfg.train
        qs = self.points(n)
        qg = self.points(n)  # global goals; a local_fraction of them is replaced below
        n_loc = int(round(tc.local_fraction * n))
        todo = np.arange(n_loc)
        d = self.dec.dim
        for _ in range(20):
            if len(todo) == 0:
                break
            u = self.rng.normal(size=(len(todo), d))
            u /= np.linalg.norm(u, axis=1, keepdims=True) + 1e-12
            g = qs[todo] + u * self.rng.uniform(0, tc.local_extent, size=(len(todo), 1))
            ok = self.world.in_bounds(g) & self.dec.covers(g)
            ok[ok] &= self.world.distance(g[ok]) >= -0.05
            qg[todo[ok]] = g[ok]
            todo = todo[~ok]
        return qs, qg

    def batch(self, n: int, device: str | torch.device = "cpu", dtype=torch.float32,
              extra: tuple[np.ndarray, np.ndarray] | None = None, needs: frozenset | None = None) -> PairBatch:
        """``n`` pairs with their target speeds as tensors on ``device``, and what the loss terms ``needs``
        (``sight``: sight-line times, ``normals``: wall normals; :data:`fbnt_ompl.train.losses.term.NEEDS`;
        None = what the config's enabled terms need, :func:`fbnt_ompl.train.losses.needs`).

        ``extra`` (starts, goals ``[m, d]``, e.g. mined pairs) replaces up to ``m`` of the sampled pairs;
        those with an end outside the covered map are dropped.
        """
        if extra is not None and len(extra[0]):
            es, eg = extra
            ok = self.dec.covers(es) & self.dec.covers(eg) & self.world.in_bounds(es) & self.world.in_bounds(eg)
            es, eg = es[ok][:n], eg[ok][:n]
            qs, qg = self.pairs(n - len(es)) if n > len(es) else (es[:0], eg[:0])
            qs, qg = np.concatenate([qs, es]), np.concatenate([qg, eg])
        else:
            qs, qg = self.pairs(n)
        if needs is None:
            from fbnt_ompl.train.losses import needs as term_needs

            needs = term_needs(self.cfg)
        sp = self.cfg.speed
        ss = target_speed(self.world.distance(qs), self.r, sp)
        sg = target_speed(self.world.distance(qg), self.r, sp)
        t = lambda a: torch.as_tensor(a, dtype=dtype, device=device)  # noqa: E731
        sight = ns = ng = None
        if "sight" in needs:
            sight = t(sight_line_times(self.world, self.r, self.cfg, qs, qg))
        if "normals" in needs:
            ns, ng = t(wall_normals(self.world, qs)), t(wall_normals(self.world, qg))
        return PairBatch(t(qs), t(qg), t(ss), t(sg), sight, ns, ng)
