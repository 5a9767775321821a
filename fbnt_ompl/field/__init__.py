"""FB-NTFields time fields (Liu et al., arXiv 2506.12742): decomposition, model, training, path descent.

Public entry points:

* :class:`~fbnt_ompl.field.config.FieldConfig` - every setting, validated.
* :func:`~fbnt_ompl.field.trainer.train` - train a field for a :class:`~fbnt_ompl.world.GridWorld`.
* :func:`~fbnt_ompl.field.checkpoint.save_field` / :func:`~fbnt_ompl.field.checkpoint.load_field`.
* :meth:`TimeField.time_and_grad(q, q_other) <fbnt_ompl.field.model.TimeField.time_and_grad>` - fast
  numpy inference of ``T`` and ``dT/dq`` for planners.
* :func:`~fbnt_ompl.field.descent.extract_paths` - batched bidirectional path descent (paper eq. 9).
* :func:`~fbnt_ompl.field.speed.target_speed` - the TSDF speed model S* of paper Sec. III-E, numpy or torch.
"""

from fbnt_ompl.field.checkpoint import load_field, save_field
from fbnt_ompl.field.config import DecompositionConfig, FieldConfig, ModelConfig, SpeedConfig, TrainConfig
from fbnt_ompl.field.descent import DescentResult, extract_paths
from fbnt_ompl.field.model import TimeField
from fbnt_ompl.field.speed import target_speed
from fbnt_ompl.field.trainer import train

__all__ = ["DecompositionConfig", "DescentResult", "FieldConfig", "ModelConfig", "SpeedConfig", "TimeField",
           "TrainConfig", "extract_paths", "load_field", "save_field", "target_speed", "train"]
