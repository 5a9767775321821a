"""The physics of training: the Eikonal residual between the field's speed and the target S* (paper eq. 8).

The field's speed at both ends of a pair, ``S = 1 / |grad T|``, is compared with the (progressively blended)
target speed S* of the TSDF model. Forms (:class:`~fbnt_ompl.field.train_config.EikonalConfig`): ``inverse``
``(sqrt(S*/S) - 1)^2`` (the default) and ``paper`` ``(sqrt(S/S*) - 1)^2`` (eq. 8), summed over both ends.
"""

from __future__ import annotations

import torch

from fbnt_ompl.train.losses.term import Evaluation, Term


class Eikonal(Term):
    """The Eikonal residual at both ends of each pair; always on (the base of the step's loss, unweighted)."""

    key = "eikonal"

    @property
    def weight(self) -> float:
        return 1.0

    def loss(self, model, ev: Evaluation, b, bounds) -> torch.Tensor:
        rs, rg = ev.ss / ev.ts, ev.sg / ev.tg  # [N] S / S*
        if self.settings.form == "paper":
            return (torch.sqrt(rs) - 1) ** 2 + (torch.sqrt(rg) - 1) ** 2  # [N], eq. 8
        return (torch.rsqrt(rs) - 1) ** 2 + (torch.rsqrt(rg) - 1) ** 2  # [N]
