"""What every term of the training loss shares: the :class:`Term` interface and the batch's :class:`Evaluation`.

A term declares the section of :class:`~fbnt_ompl.field.train_config.TrainConfig` that holds its settings, what it
needs (:data:`NEEDS`: from the field's evaluation, from the sampler, from mining) and what it penalises
(:meth:`Term.loss`). Per-pair terms give one value per pair, summed over the terms before the batch mean; the others
give one value per batch (:class:`~fbnt_ompl.train.losses.StepLoss` adds them).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.field.speed import max_speed

NEEDS = {
    "grads": "the input gradients dT/dqs, dT/dqg at both ends of each pair (the field's evaluation)",
    "sight": "the travel time of each pair's straight segment where the robot can travel it (the sampler)",
    "normals": "unit vectors away from the nearest obstacle at both ends of each pair (the sampler)",
    "path_bounds": "pairs along refined paths of the mining rounds and the travel time between them (the miner)",
}
"""What a term can ask for, and who provides it."""


def speed_blend(cfg: FieldConfig, progress: float) -> float:
    """Weight a of the progressive speed ``a S* + (1 - a) S*_max`` at ``progress`` in [0, 1] of training."""
    tc = cfg.train
    if tc.progressive_start >= 1:
        return 1.0
    return tc.progressive_start + (1 - tc.progressive_start) * min(1.0, progress / tc.progressive_fraction)


@dataclass
class Evaluation:
    """The field evaluated once on a batch, shared by the per-pair terms."""

    t: torch.Tensor
    """T(qs, qg) ``[N]``, differentiable in the weights."""
    ss: torch.Tensor
    """The field's speed 1 / |dT/dqs| at the starts ``[N]``."""
    sg: torch.Tensor
    """The field's speed at the goals ``[N]``."""
    ts: torch.Tensor
    """The training target speed (the progressive blend of S*) at the starts ``[N]``."""
    tg: torch.Tensor
    """The training target speed at the goals ``[N]``."""
    gs: torch.Tensor | None = None
    """dT/dqs ``[N, d]`` (per metre) when a term needs ``grads``."""
    gg: torch.Tensor | None = None
    """dT/dqg ``[N, d]``."""
    blend: float = 1.0
    """Weight a of the progressive speed at this step."""
    progress: float = 1.0
    """Fraction of training done."""

    @classmethod
    def of(cls, model, b, cfg: FieldConfig, progress: float, grads: bool, dense: bool = False) -> "Evaluation":
        """T, the speeds (and with ``grads`` the input gradients) of ``model`` on batch ``b`` and the blended
        targets at ``progress``; ``dense`` evaluates every subdomain."""
        out = model.time_and_speed(b.qs, b.qg, create_graph=True, dense=dense, with_grads=grads)
        a = speed_blend(cfg, progress)
        top = max_speed(cfg.speed)
        ts, tg = a * b.ss + (1 - a) * top, a * b.sg + (1 - a) * top  # [N] blended targets S*
        gs, gg = (out[3], out[4]) if grads else (None, None)
        return cls(out[0], out[1], out[2], ts, tg, gs, gg, a, progress)


class Term:
    """One term of the training loss (subclasses set ``key``, ``needs``, ``per_pair`` and :meth:`loss`)."""

    key: str = ""
    """Its settings section of ``TrainConfig`` (``cfg.train.<key>``)."""
    needs: frozenset = frozenset()
    """What it needs (keys of :data:`NEEDS`)."""
    per_pair: bool = True
    """One value per pair ``[N]`` (True) or per batch (a scalar)."""

    def __init__(self, cfg: FieldConfig, world=None, device: torch.device | str = "cpu", share=None):
        """``world`` and ``device`` for terms that look the map up themselves (TD); ``share`` maps a per-step count
        to this worker's share in a data-parallel training (identity when None)."""
        self.cfg = cfg
        self.settings = getattr(cfg.train, self.key)

    @property
    def weight(self) -> float:
        """The factor of :meth:`loss` in the step's loss."""
        return float(self.settings.weight)

    def enabled(self) -> bool:
        """Whether the term is part of this training (its weight is above 0)."""
        return self.weight > 0

    def applies(self, model, ev: Evaluation, b, bounds) -> bool:
        """Whether the term counts at this step (e.g. once its start is reached, or when its data is there)."""
        return True

    def loss(self, model, ev: Evaluation, b, bounds) -> torch.Tensor:
        """The unweighted term on batch ``b`` (``[N]`` when ``per_pair``, else a scalar)."""
        raise NotImplementedError
