"""Domain decomposition: a grid of overlapping box subdomains over the map bounds (paper Sec. III-A).

The map bounds ``[lo, hi]`` (by default shrunk to the bounding box of the free cells plus one
cell, see ``DecompositionConfig.bounds``) are cut into ``n_1 x ... x n_d`` core cells of width ``cell``; each
subdomain's box is its core cell widened by ``overlap * cell`` on every side. Because
``0 < overlap <= 0.5``, a point lies in at most two boxes per axis, so at most ``2^d`` windows are
non-zero at any point: :meth:`Decomposition.candidates_np` / ``candidates_torch`` list those
``2^d`` candidates per point without looking at the others. Subdomains whose box holds no free cell
are dropped; every free cell lies inside its own core cell, hence strictly inside a kept box, and
:meth:`check` verifies that the kept boxes cover the free space and overlap their neighbours.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.config import DecompositionConfig
from fbnt_ompl.field.windows import _profile_np, window_torch
from fbnt_ompl.core.world import GridWorld

if TYPE_CHECKING:
    import torch

log = logging.getLogger(__name__)


@dataclass
class Decomposition:
    """Kept subdomains of a grid decomposition, with lookups for the ones containing a point."""

    lo: np.ndarray
    """Lower corner of the decomposed region (map bounds or free-space bounding box) in metres, ``[d]``."""
    hi: np.ndarray
    """Upper corner in metres, ``[d]``."""
    counts: np.ndarray
    """Core cells per axis, ``[d]`` int."""
    overlap: float
    """Box widening on every side as a fraction of the core cell width."""
    kept: np.ndarray
    """Grid indices of the kept subdomains, ``[n_sub, d]`` int."""
    window: str = "gaussian"
    """Window kind (see :mod:`fbnt_ompl.field.windows`)."""
    sigma: float = 0.5
    """Gaussian window standard deviation in box half-widths."""
    power: float = 2.0
    """Window exponent."""
    coarse: "Decomposition | None" = None
    """The coarse level under these subdomains (``DecompositionConfig.coarse_width``; its own ``coarse`` is None),
    or None for one level."""

    def __post_init__(self) -> None:
        self.lo = np.asarray(self.lo, float)
        self.hi = np.asarray(self.hi, float)
        self.counts = np.asarray(self.counts, np.int64)
        self.kept = np.asarray(self.kept, np.int64).reshape(-1, len(self.lo))
        self.cell = (self.hi - self.lo) / self.counts  # [d] metres
        self.centres = self.lo + (self.kept + 0.5) * self.cell  # [n_sub, d]
        self.half = np.broadcast_to((0.5 + self.overlap) * self.cell, self.centres.shape).copy()  # [n_sub, d]
        self.box_lo = self.centres - self.half  # [n_sub, d]
        self.box_hi = self.centres + self.half  # [n_sub, d]
        self.grid_to_kept = -np.ones(int(np.prod(self.counts)), np.int64)  # [n_total]
        self.grid_to_kept[np.ravel_multi_index(tuple(self.kept.T), tuple(self.counts))] = np.arange(len(self.kept))
        self._strides = np.r_[np.cumprod(self.counts[::-1])[::-1][1:], 1].astype(np.int64)  # row-major, [d]
        self._bits = np.array(list(itertools.product([0, 1], repeat=self.dim)), np.int64)  # [2^d, d]
        self._torch_cache: dict = {}

    # --- construction --------------------------------------------------------------------
    @classmethod
    def build(cls, world: GridWorld, cfg: DecompositionConfig) -> "Decomposition":
        """Grid over ``world``'s bounds per ``cfg``, dropping boxes without free cells, and with ``cfg.coarse_width``
        the coarse level over the same region; both checked by :meth:`check`."""
        cfg.validate(world.dim)
        lo, hi = world.lo, world.hi
        if cfg.bounds == "free" and (~world.occupied).any():
            cells = np.argwhere(~world.occupied)  # [M, d]
            lo = np.maximum(world.origin + (cells.min(0) - 1) * world.resolution, world.lo)
            hi = np.minimum(world.origin + (cells.max(0) + 2) * world.resolution, world.hi)
        cells = lambda width: np.maximum(np.ceil((hi - lo) / width - 1e-9), 1).astype(np.int64)  # noqa: E731
        counts = np.array(cfg.subdomains, np.int64) if cfg.subdomains is not None else cells(cfg.target_width)
        dec = cls._grid(world, lo, hi, counts, cfg)
        if cfg.coarse_width > 0:
            coarse = cells(cfg.coarse_width)
            if np.prod(coarse) >= np.prod(counts):
                raise InputError(f"coarse_width {cfg.coarse_width}: gives {'x'.join(map(str, coarse))} coarse "
                                 f"subdomains, expected fewer than the {'x'.join(map(str, counts))} of the fine level")
            dec.coarse = cls._grid(world, lo, hi, coarse, cfg)
            dec.coarse.check(world)
        dec.check(world)
        return dec

    @classmethod
    def _grid(cls, world: GridWorld, lo: np.ndarray, hi: np.ndarray, counts: np.ndarray,
              cfg: DecompositionConfig) -> "Decomposition":
        """The ``counts`` grid over ``[lo, hi]``, keeping the boxes that hold free cells (one level, unchecked)."""
        cell = (hi - lo) / counts
        free = ~world.occupied
        shape = np.array(world.occupied.shape)
        kept = []
        for g in itertools.product(*[range(n) for n in counts]):  # once per build, not per training step
            c = lo + (np.array(g) + 0.5) * cell
            h = (0.5 + cfg.overlap) * cell
            a = np.clip(np.ceil((c - h - world.origin) / world.resolution - 0.5), 0, shape).astype(int)
            b = np.clip(np.floor((c + h - world.origin) / world.resolution - 0.5) + 1, 0, shape).astype(int)
            block = free[tuple(slice(i, j) for i, j in zip(a, b))]
            if block.size and block.any():
                kept.append(g)
        if not kept:
            raise InputError(f"map '{world.name}': no subdomain contains free space")
        log.info("decomposition %s: kept %d of %d subdomains (cell %s m, overlap %.2f)",
                 "x".join(map(str, counts)), len(kept), int(np.prod(counts)), np.round(cell, 3).tolist(), cfg.overlap)
        return cls(lo, hi, counts, cfg.overlap, np.array(kept), cfg.window, cfg.window_sigma, cfg.window_power)

    @property
    def dim(self) -> int:
        """Number of spatial dimensions."""
        return len(self.lo)

    @property
    def n_sub(self) -> int:
        """Number of kept subdomains."""
        return len(self.kept)

    # --- which subdomains contain a point -------------------------------------------------------
    def candidates_np(self, x: np.ndarray) -> np.ndarray:
        """Kept-subdomain indices of the ``2^d`` boxes that may contain each point ``x [N, d]`` -> ``[N, 2^d]`` (-1 = none)."""
        u = (np.asarray(x, float) - self.lo) / self.cell  # [N, d]
        i0 = np.clip(np.floor(u), 0, self.counts - 1).astype(np.int64)  # [N, d]
        nb = np.where(u - i0 >= 0.5, i0 + 1, i0 - 1)  # [N, d]
        g = np.where(self._bits[None] == 1, nb[:, None, :], i0[:, None, :])  # [N, 2^d, d]
        ok = np.all((g >= 0) & (g < self.counts), axis=-1)  # [N, 2^d]
        flat = np.zeros(ok.shape, np.int64)
        flat[ok] = (g[ok] * self._strides).sum(-1)
        return np.where(ok, self.grid_to_kept[flat], -1)

    def weights_np(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Candidates ``[N, 2^d]``, raw window values ``[N, 2^d]`` and their gradients ``[N, 2^d, d]`` (per metre).

        Separable: all boxes have the same half-widths, so the 1D window profiles of the two candidate
        cells per axis are computed once (``[N, d, 2]``) and combined per candidate. Invalid candidates
        (off the grid or dropped) get index 0 and weight 0.
        """
        x = np.asarray(x, float)
        u = (x - self.lo) / self.cell  # [N, d] in cell units
        i0 = np.minimum(np.maximum(np.floor(u), 0), self.counts - 1)  # [N, d]
        nb = np.where(u - i0 >= 0.5, i0 + 1, i0 - 1)
        cells = np.stack([i0, nb], axis=-1)  # [N, d, 2] candidate grid index per axis
        half = 0.5 + self.overlap  # box half-width in cell units
        p, dp = _profile_np((u[..., None] - cells - 0.5) / half, self.window, self.sigma, self.power)  # [N, d, 2]
        ok = (cells >= 0) & (cells < self.counts[:, None])  # [N, d, 2]
        ax = np.arange(self.dim)
        bits = self._bits  # [K, d]
        ps = p[:, ax, bits]  # [N, K, d] per-axis factors of each candidate
        ds = dp[:, ax, bits] / (half * self.cell)  # [N, K, d] per metre
        flat = (np.maximum(cells[:, ax, bits], 0).astype(np.int64) * self._strides).sum(-1)  # [N, K]
        idx = self.grid_to_kept[np.minimum(flat, len(self.grid_to_kept) - 1)]
        valid = ok[:, ax, bits].all(-1) & (idx >= 0)  # [N, K]
        if self.dim == 2:
            w = ps[..., 0] * ps[..., 1]
            dw = ds * ps[..., ::-1]
        else:
            ones = np.ones(ps.shape[:-1] + (1,))
            before = np.concatenate([ones, np.cumprod(ps[..., :-1], axis=-1)], axis=-1)
            after = np.concatenate([np.cumprod(ps[..., :0:-1], axis=-1)[..., ::-1], ones], axis=-1)
            w = before[..., -1] * ps[..., -1]
            dw = ds * before * after
        w = w * valid
        dw = dw * valid[..., None]
        return np.where(valid, idx, 0), w, dw

    def _t(self, name: str, device, dtype=None) -> torch.Tensor:
        """The array ``name`` as a tensor on ``device`` (cached; torch is imported by the torch paths only)."""
        import torch

        key = (name, str(device), dtype)
        if key not in self._torch_cache:
            arr = getattr(self, name) if name != "bits" else self._bits
            t = torch.as_tensor(np.array(arr, copy=True), device=device)
            self._torch_cache[key] = t.to(dtype) if dtype is not None else t
        return self._torch_cache[key]

    def candidates_torch(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Candidates ``[N, 2^d]`` (invalid -> 0) and raw window values ``[N, 2^d]`` differentiable in ``x [N, d]``."""
        import torch

        dev, dt = x.device, x.dtype
        lo, cell = self._t("lo", dev, dt), self._t("cell", dev, dt)
        counts = self._t("counts", dev)
        with torch.no_grad():
            u = (x - lo) / cell  # [N, d]
            i0 = torch.minimum(torch.clamp(torch.floor(u), min=0).long(), counts - 1)  # [N, d]
            nb = torch.where(u - i0 >= 0.5, i0 + 1, i0 - 1)
            bits = self._t("bits", dev)[None]  # [1, 2^d, d]
            g = torch.where(bits == 1, nb[:, None, :], i0[:, None, :])  # [N, 2^d, d]
            ok = ((g >= 0) & (g < counts)).all(-1)  # [N, 2^d]
            flat = (g.clamp_min(0) * self._t("_strides", dev)).sum(-1)
            flat = torch.where(ok, flat, torch.zeros_like(flat))
            idx = torch.where(ok, self._t("grid_to_kept", dev)[flat], torch.full_like(flat, -1))
            valid = idx >= 0
            idx = idx.clamp_min(0)
        centres, half = self._t("centres", dev, dt)[idx], self._t("half", dev, dt)[idx]  # [N, 2^d, d]
        w = window_torch(x[:, None, :], centres, half, self.window, self.sigma, self.power)  # [N, 2^d]
        return idx, torch.where(valid, w, torch.zeros_like(w))

    def dense_weights_torch(self, x: torch.Tensor) -> torch.Tensor:
        """Raw window values of every kept subdomain at every point, ``[n_sub, N]`` (dense reference path)."""
        c, h = self._t("centres", x.device, x.dtype), self._t("half", x.device, x.dtype)
        return window_torch(x[None, :, :], c[:, None, :], h[:, None, :], self.window, self.sigma, self.power)

    def window_sum_np(self, x: np.ndarray) -> np.ndarray:
        """Sum of raw windows at points ``[N, d]`` -> ``[N]``; zero means not covered by any kept box (compiled:
        :func:`~fbnt_ompl.field.kernels.fbnt.window_sums`, the values of :meth:`weights_np` without gradients)."""
        from fbnt_ompl.field.kernels.fbnt import window_args, window_sums

        return window_sums(np.ascontiguousarray(np.atleast_2d(x), dtype=float), *window_args(self))

    def covers(self, x: np.ndarray) -> np.ndarray:
        """Whether each point ``[N, d]`` has a positive window sum, ``[N]``."""
        return self.window_sum_np(np.atleast_2d(x)) > 0

    def nearest(self, x: np.ndarray) -> np.ndarray:
        """Index of the kept subdomain with the nearest centre for each point ``[N, d]`` -> ``[N]``."""
        d2 = ((np.asarray(x, float)[:, None, :] - self.centres[None]) ** 2).sum(-1)  # [N, n_sub]
        return d2.argmin(1)

    # --- invariants ----------------------------------------------------------------------------
    def check(self, world: GridWorld) -> None:
        """Raise InputError when kept boxes miss free cells; warn when kept boxes form several groups."""
        free_pts = world.cell_centres()[~world.occupied]  # [M, d]
        cov = self.covers(free_pts) if len(free_pts) else np.zeros(0, bool)
        if len(cov) and not cov.all():
            bad = free_pts[~cov][0]
            raise InputError(f"decomposition leaves {int((~cov).sum())} free cells uncovered, "
                             f"e.g. at {np.round(bad, 3).tolist()} m")
        # overlap graph: kept boxes are neighbours when their grid indices differ by at most 1 per axis
        n = self.n_sub
        adj = np.all(np.abs(self.kept[:, None, :] - self.kept[None, :, :]) <= 1, axis=-1)  # [n, n]
        seen = np.zeros(n, bool)
        groups = 0
        for s in range(n):
            if seen[s]:
                continue
            groups += 1
            stack = [s]
            seen[s] = True
            while stack:
                t = stack.pop()
                for u in np.flatnonzero(adj[t] & ~seen):
                    seen[u] = True
                    stack.append(u)
        self.groups = groups
        if groups > 1:
            log.warning("kept subdomains form %d groups that do not overlap each other; "
                        "the field is only meaningful within each group", groups)

    # --- storage ---------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain dict for checkpoints."""
        return {"lo": self.lo.tolist(), "hi": self.hi.tolist(), "counts": self.counts.tolist(),
                "overlap": float(self.overlap), "kept": self.kept.tolist(), "window": self.window,
                "sigma": float(self.sigma), "power": float(self.power),
                **({"coarse": self.coarse.to_dict()} if self.coarse is not None else {})}

    @classmethod
    def from_dict(cls, d: dict) -> "Decomposition":
        """Inverse of :meth:`to_dict`."""
        return cls(np.array(d["lo"]), np.array(d["hi"]), np.array(d["counts"]), float(d["overlap"]),
                   np.array(d["kept"]), d["window"], float(d["sigma"]), float(d["power"]),
                   cls.from_dict(d["coarse"]) if d.get("coarse") is not None else None)

    def __repr__(self) -> str:
        coarse = f", coarse={self.coarse!r}" if self.coarse is not None else ""
        return (f"Decomposition({'x'.join(map(str, self.counts))}, kept={self.n_sub}, "
                f"cell={np.round(self.cell, 3).tolist()} m, overlap={self.overlap}{coarse})")
