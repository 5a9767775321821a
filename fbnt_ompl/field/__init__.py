"""FB-NTFields time fields (Liu et al., arXiv 2506.12742): configuration, decomposition, windows, the two
representations and their compiled twins, checkpoints.

Public entry points (training is :func:`fbnt_ompl.train.trainer.train`, path descent
:func:`fbnt_ompl.descent.descent.extract_paths`):

* :class:`~fbnt_ompl.field.config.FieldConfig` - every setting, validated.
* :func:`~fbnt_ompl.field.checkpoint.save_field` / :func:`~fbnt_ompl.field.checkpoint.load_field`.
* :meth:`TimeField.time_and_grad(q, q_other) <fbnt_ompl.field.fbnt.TimeField.time_and_grad>` - fast
  numpy inference of ``T`` and ``dT/dq`` for planners.
* :func:`~fbnt_ompl.field.speed.target_speed` - the TSDF speed model S* of paper Sec. III-E, numpy or torch.
"""


import importlib

_EXPORTS = {"DecompositionConfig": "config", "FieldConfig": "config", "ModelConfig": "config", "SpeedConfig": "config",
            "TrainConfig": "config", "TimeField": "fbnt", "load_field": "checkpoint", "save_field": "checkpoint",
            "target_speed": "speed"}
"""Each public name and its module, imported on first use: the package's modules import torch only where they
train or evaluate with it, so planning from a checkpoint does not load torch (its import is over a second)."""

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
