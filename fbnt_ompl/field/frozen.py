"""A trained FB-NTFields field for inference without torch: its weights as numpy arrays and its compiled twin.

Planners never differentiate in the weights: every descent step, the subgoal graph, the refinement and the
cost-to-go heuristics call the compiled twin (:class:`~fbnt_ompl.field.kernels.fbnt.FastField`) and eq. 6 on
embeddings. :class:`FrozenField` offers those from a checkpoint's numpy copy
(:func:`~fbnt_ompl.field.checkpoint.read_checkpoint_np`, loaded by
:func:`~fbnt_ompl.field.checkpoint.load_inference_field`), so ``fbnt-ompl plan`` and ``FBNTPlanner(si, "M.pt")`` start
without importing torch (over a second of a plan process), with the numpy methods the torch module
:class:`~fbnt_ompl.field.fbnt.TimeField` has (:class:`~fbnt_ompl.field.inference.FBNTInference`, shared).
"""

from __future__ import annotations

from fbnt_ompl.field.inference import FBNTInference, encoder_params
from fbnt_ompl.field.representation import FieldFacts


class FrozenEncoders:
    """One level's subdomain encoders as numpy (:func:`~fbnt_ompl.field.inference.encoder_params`, as the torch
    module's :meth:`~fbnt_ompl.field.network.SubdomainEncoders.numpy_params`)."""

    def __init__(self, state: dict, prefix: str, omega: float):
        """``state``: a checkpoint's ``state_dict`` as numpy arrays; ``prefix``: ``encoders`` or ``coarse``."""
        own = {k[len(prefix) + 1:]: v for k, v in state.items() if k.startswith(prefix + ".")}
        if "freqs" not in own or "weights.0" not in own:
            raise KeyError(f"{prefix}.weights / {prefix}.freqs")
        self.params = encoder_params(own, omega)
        """Frequencies ``[n_sub, d, p]``, weights ``[n_sub, in, out]``, biases ``[n_sub, out]`` (float64), omega."""
        self.freqs = self.params["freqs"]
        for i, (w, b) in enumerate(zip(self.params["W"], self.params["b"])):
            if w.shape[0] != len(self.freqs) or b.shape != (w.shape[0], w.shape[2]):
                raise ValueError(f"{prefix} layer {i}: weights {w.shape} and biases {b.shape} do not match")

    def numpy_params(self) -> dict:
        """Frequencies, weights and biases (float64) and omega, as the compiled twin takes them."""
        return self.params

    def n_params(self) -> int:
        """Trainable parameters (the fixed frequencies are not counted)."""
        return sum(w.size + b.size for w, b in zip(self.params["W"], self.params["b"]))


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
