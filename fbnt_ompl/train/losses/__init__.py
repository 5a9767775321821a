"""The training loss as declared terms, one class per term (FBPINNs' problem: what it needs and what it penalises).

:class:`StepLoss` is one optimiser step's loss: the field evaluated once on the batch (:class:`~.term.Evaluation`),
the per-pair terms summed pair by pair and averaged over the batch, then the per-batch terms added, each with its
weight. The terms, in the order they are added (their settings are the sections of
:class:`~fbnt_ompl.field.train_config.TrainConfig` of the same name):

- :class:`~.eikonal.Eikonal` (``eikonal``, eq. 8; always on),
- :class:`~.bounds.LowerBound` (``lower_bound``), :class:`~.bounds.UpperBound` (``upper_bound``, experimental),
- :class:`~.seam.Seam` (``seam``, experimental), :class:`~.wall_normal.WallNormal` (``wall_normal``),
- :class:`~.td.TemporalDifference` (``td``), :class:`~.bounds.PathBound` (``path_bound``, experimental).

The sampler and the miner fill what the enabled terms need (:attr:`StepLoss.needs`).
"""

from __future__ import annotations

import torch

from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.train.losses.bounds import LowerBound, PathBound, UpperBound
from fbnt_ompl.train.losses.eikonal import Eikonal
from fbnt_ompl.train.losses.seam import Seam
from fbnt_ompl.train.losses.td import TemporalDifference
from fbnt_ompl.train.losses.term import Evaluation, Term
from fbnt_ompl.train.losses.wall_normal import WallNormal

TERM_CLASSES = (Eikonal, LowerBound, UpperBound, Seam, WallNormal, TemporalDifference, PathBound)
"""Every term, in the order of :data:`fbnt_ompl.field.train_config.TERMS`."""


def enabled_terms(cfg: FieldConfig, world=None, device: torch.device | str = "cpu", share=None) -> list[Term]:
    """The terms of ``cfg`` that are on, in order (``world`` is needed by the TD term; ``share`` maps a per-step
    count to this worker's share in a data-parallel training)."""
    out = []
    for kls in TERM_CLASSES:
        term = kls(cfg, world, device, share)
        if term.enabled():
            out.append(term)
    return out


def needs(cfg: FieldConfig) -> frozenset:
    """What the enabled terms of ``cfg`` need (keys of :data:`~.term.NEEDS`)."""
    return frozenset().union(*(kls.needs for kls in TERM_CLASSES if kls(cfg).enabled()))


class StepLoss(torch.nn.Module):
    """The loss of one optimiser step of ``model`` (a module around the field, so that ``DistributedDataParallel``
    can run it: its forward prepares the gradient averaging of the backward pass)."""

    def __init__(self, model, world, cfg: FieldConfig, device: torch.device | str = "cpu", share=None):
        super().__init__()
        self.model, self.cfg = model, cfg
        self.terms = enabled_terms(cfg, world, device, share)
        self.needs = frozenset().union(*(t.needs for t in self.terms))
        """What the enabled terms need from the batch and the miner (keys of :data:`~.term.NEEDS`)."""

    def forward(self, b, progress: float, bounds=None, dense: bool = False) -> torch.Tensor:
        """The weighted sum of the terms on batch ``b`` at ``progress`` in [0, 1] of training; ``bounds`` are the
        step's path-bound pairs ``a, b [n, d]`` and times ``c [n]`` (tensors) when mining provides them."""
        return step_loss(self.model, self.terms, b, self.cfg, progress, bounds, dense, grads="grads" in self.needs)


def step_loss(model, terms: list[Term], b, cfg: FieldConfig, progress: float, bounds=None, dense: bool = False,
              grads: bool | None = None) -> torch.Tensor:
    """The loss of ``terms`` on batch ``b`` (see :class:`StepLoss`); the first term is the Eikonal residual.
    ``grads``: whether a term needs the input gradients (None: asks the terms)."""
    if grads is None:
        grads = any("grads" in t.needs for t in terms)
    ev = Evaluation.of(model, b, cfg, progress, grads=grads, dense=dense)
    pairs = None  # [N]
    for term in terms:
        if term.per_pair and term.applies(model, ev, b, bounds):
            v = term.loss(model, ev, b, bounds)
            pairs = v if pairs is None else pairs + term.weight * v
    loss = pairs.mean()
    for term in terms:
        if not term.per_pair and term.applies(model, ev, b, bounds):
            loss = loss + term.weight * term.loss(model, ev, b, bounds)
    return loss


def pair_loss(model, b, cfg: FieldConfig, dense: bool = False, progress: float = 1.0) -> torch.Tensor:
    """Mean over batch ``b`` of the per-pair terms of ``cfg`` (the held-out loss; differentiable in the weights);
    the batch must carry what they need (:meth:`PairSampler.batch` with ``needs``)."""
    terms = [t for t in (kls(cfg) for kls in TERM_CLASSES if kls.per_pair) if t.enabled()]
    return step_loss(model, terms, b, cfg, progress, None, dense)


__all__ = ["StepLoss", "Term", "Evaluation", "TERM_CLASSES", "enabled_terms", "needs", "pair_loss", "step_loss"]
