"""A trained FB-NTFields field for inference without torch: its weights as numpy arrays and its compiled twin.

Planners never differentiate in the weights: every descent step, the subgoal graph, the refinement and the
cost-to-go heuristics call the compiled twin (:class:`~fbnt_ompl.field.kernels.fbnt.FastField`) and eq. 6 on
embeddings. :class:`FrozenField` offers those from a checkpoint's numpy copy
(:func:`~fbnt_ompl.field.checkpoint.read_checkpoint_np`), so ``fbnt-ompl plan`` and ``FBNTPlanner(si, "M.pt")`` start
without importing torch (over a second of a plan process), with the numpy methods the torch module
:class:`~fbnt_ompl.field.fbnt.TimeField` has (:class:`~fbnt_ompl.field.inference.FBNTInference`, shared).
"""

from __future__ import annotations

import os

import numpy as np

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.inference import FBNTInference
from fbnt_ompl.field.representation import FieldFacts


class FrozenEncoders:
    """One level's subdomain encoders as numpy (what :meth:`SubdomainEncoders.numpy_params
    <fbnt_ompl.field.network.SubdomainEncoders.numpy_params>` gives of the torch module)."""

    def __init__(self, state: dict, prefix: str, omega: float):
        """``state``: a checkpoint's ``state_dict`` as numpy arrays; ``prefix``: ``encoders`` or ``coarse``."""
        n_layers = sum(1 for k in state if k.startswith(f"{prefix}.weights."))
        if n_layers == 0 or f"{prefix}.freqs" not in state:
            raise KeyError(f"{prefix}.weights / {prefix}.freqs")
        self.freqs = np.asarray(state[f"{prefix}.freqs"], np.float64)  # [n_sub, d, p]
        self.weights = [np.asarray(state[f"{prefix}.weights.{i}"], np.float64) for i in range(n_layers)]  # [n_sub, in, out]
        self.biases = [np.asarray(state[f"{prefix}.biases.{i}"], np.float64)[:, 0, :] for i in range(n_layers)]  # [n_sub, out]
        self.omega = float(omega)
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            if w.shape[0] != len(self.freqs) or b.shape != (w.shape[0], w.shape[2]):
                raise ValueError(f"{prefix} layer {i}: weights {w.shape} and biases {b.shape} do not match")

    def numpy_params(self) -> dict:
        """Frequencies, weights and biases (float64) and omega, as the compiled twin takes them."""
        return {"freqs": self.freqs, "W": self.weights, "b": self.biases, "omega": self.omega}

    def n_params(self) -> int:
        """Trainable parameters (the fixed frequencies are not counted)."""
        return sum(w.size + b.size for w, b in zip(self.weights, self.biases))


class FrozenField(FBNTInference, FieldFacts):
    """A trained fbnt field for inference: config, decomposition, stored facts (``meta``) and the compiled twin,
    with the numpy methods of :class:`~fbnt_ompl.field.fbnt.TimeField` and the same values. Not trainable."""

    def __init__(self, dec, cfg, state: dict, meta: dict | None = None):
        """``dec``: the :class:`~fbnt_ompl.field.decomposition.Decomposition`; ``cfg``: the
        :class:`~fbnt_ompl.field.config.FieldConfig`; ``state``: the checkpoint's ``state_dict`` as numpy arrays."""
        if cfg.method != "fbnt":
            raise ValueError(f"a frozen field is an fbnt field, not {cfg.method}")
        self.dec, self.cfg = dec, cfg
        self.encoders = FrozenEncoders(state, "encoders", cfg.model.omega)
        self.coarse = FrozenEncoders(state, "coarse", cfg.model.omega) if dec.coarse is not None else None
        if len(self.encoders.freqs) != dec.n_sub or (self.coarse is not None and
                                                     len(self.coarse.freqs) != dec.coarse.n_sub):
            raise ValueError("the weights' subdomain count differs from the decomposition's")
        self.meta = meta or {}
        """The stored map facts and extras (``{"map": ..., "extra": ...}``, as a loaded TimeField's)."""
        self._fast = None

    def levels(self) -> list:
        """The subdomains and their encoders, then the coarse level's when there is one."""
        out = [(self.dec, self.encoders)]
        if self.coarse is not None:
            out.append((self.dec.coarse, self.coarse))
        return out

    def n_params(self) -> int:
        """Trainable parameter count (both levels)."""
        return sum(enc.n_params() for _, enc in self.levels())

    def __getstate__(self) -> dict:
        """Copies and pickles leave the compiled twin behind (numba objects do not pickle); it is rebuilt on use."""
        return {**self.__dict__, "_fast": None}

    @property
    def fast(self):
        """The compiled twin (:class:`~fbnt_ompl.field.kernels.fbnt.FastField`), built once (the weights are fixed)."""
        if self._fast is None:
            self._fast = self.twin()
        return self._fast

    def twin(self):
        """A new compiled twin of the weights (:class:`~fbnt_ompl.field.kernels.fbnt.FastField`)."""
        from fbnt_ompl.field.kernels.fbnt import FastField

        return FastField(self)


def load_inference_field(path: str | os.PathLike, world=None, robot_radius: float | None = None,
                         force: bool = False, method: str | None = None):
    """A checkpoint's field for planning: a :class:`FrozenField` for an fbnt field (no torch when the file's numpy
    copy is cached), the torch module of the other representations (:func:`~fbnt_ompl.field.checkpoint.load_field`).
    The checks and InputErrors of ``load_field``."""
    from fbnt_ompl.field.checkpoint import check_stored, load_field, read_checkpoint_np, stored_config
    from fbnt_ompl.field.decomposition import Decomposition

    data = read_checkpoint_np(path)
    check_stored(path, data, world, robot_radius, force, method)
    try:
        cfg = stored_config(data["config"])
        if cfg.method != "fbnt":
            return load_field(path, world, robot_radius, force=force, method=method)
        return FrozenField(Decomposition.from_dict(data["decomposition"]), cfg, data["state_dict"],
                           {"map": dict(data["map"]), "extra": data.get("extra", {})})
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        raise InputError(f"{path}: inconsistent checkpoint ({str(exc).splitlines()[0][:160]})") from None
