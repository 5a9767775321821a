"""The interface every field representation offers (the class of each method: :mod:`fbnt_ompl.field.methods`).

Two representations implement it: :class:`~fbnt_ompl.field.fbnt.TimeField` (FB-NTFields: subdomain encoders
blended by windows, paper Sec. III) and :class:`~fbnt_ompl.field.single.SingleNetField` (NTFields / P-NTFields:
one network over the map). Each has a compiled twin for inference and descent (:class:`CompiledField`):
:class:`~fbnt_ompl.field.kernels.fbnt.FastField` and :class:`~fbnt_ompl.field.kernels.single.SingleFastField`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class CompiledField(Protocol):
    """A compiled twin: numpy in, numpy out, the same values as its field; what the descent steps."""

    dim: int

    def both_grads(self, qs: np.ndarray, qg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``T [N]``, ``dT/dqs [N, d]``, ``dT/dqg [N, d]`` for points in metres (T in seconds)."""

    def time_and_grad(self, q: np.ndarray, q_other: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``T(q, q_other) [N]`` and ``dT/dq [N, d]``."""

    def descend(self, qs: np.ndarray, qg: np.ndarray, active: np.ndarray, steps: np.ndarray, best: np.ndarray,
                since: np.ndarray, patience: int, n_steps: int, step: float, tol: float, max_move: float,
                guard=None, moves: np.ndarray | None = None) -> tuple[list, list]:
        """Up to ``n_steps`` steps of eq. 9 in place; the new trace points of each end."""


class Field(Protocol):
    """A trained time field T(qs, qg) (a torch module) with its compiled twin."""

    cfg: object
    dec: object

    @property
    def method(self) -> str:
        """``fbnt``, ``ntfields`` or ``pntfields``."""

    @property
    def dim(self) -> int:
        """Dimension of the configuration space."""

    @property
    def fast(self) -> CompiledField:
        """The compiled twin of the current weights."""

    def n_params(self) -> int:
        """Trainable parameters."""

    def time(self, qs, qg, dense: bool = False):
        """T for torch tensors ``[N, d]`` (eq. 6)."""

    def time_and_speed(self, qs, qg, create_graph: bool = True, dense: bool = False, with_grads: bool = False):
        """T and the predicted speeds at both ends (what the loss of eq. 8 compares with S*); ``with_grads`` adds
        the gradients of T at both ends."""

    def time_and_grad(self, q: np.ndarray, q_other: np.ndarray, chunk: int = 4096) -> tuple[np.ndarray, np.ndarray]:
        """Numpy inference of ``T`` and ``dT/dq``."""

    def both_grads(self, qs: np.ndarray, qg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Numpy inference of ``T``, ``dT/dqs`` and ``dT/dqg``."""


class FieldFacts:
    """What both representations answer from their config and decomposition (mixed into each torch module)."""

    cfg: object
    dec: object

    @property
    def method(self) -> str:
        """The representation (``FieldConfig.method``): ``fbnt``, ``ntfields`` or ``pntfields``."""
        return self.cfg.method

    @property
    def dim(self) -> int:
        """Dimension of the configuration space (the decomposition's)."""
        return self.dec.dim


def compiled(model: Field | CompiledField) -> CompiledField:
    """The compiled twin of ``model`` (a field: both representations are :class:`FieldFacts`), or ``model`` itself
    when it is a twin already (same values either way)."""
    return model.fast if isinstance(model, FieldFacts) else model
