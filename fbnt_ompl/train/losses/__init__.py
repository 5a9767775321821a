"""The terms of the training loss, one module each: :mod:`~fbnt_ompl.train.losses.eikonal` (eq. 8 and its
variants, the Euclidean lower bound) and :mod:`~fbnt_ompl.train.losses.td` (the temporal-difference term along
guarded descent steps). The trainer adds them with the weights of :class:`~fbnt_ompl.field.config.TrainConfig`."""
