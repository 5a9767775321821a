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

from fbnt_ompl.field.checkpoint import load_field, save_field
from fbnt_ompl.field.config import DecompositionConfig, FieldConfig, ModelConfig, SpeedConfig, TrainConfig
from fbnt_ompl.field.fbnt import TimeField
from fbnt_ompl.field.speed import target_speed

__all__ = ["DecompositionConfig", "FieldConfig", "ModelConfig", "SpeedConfig", "TimeField", "TrainConfig",
           "load_field", "save_field", "target_speed"]
