"""Training a field (paper eq. 8): the pair sampler, the losses and the trainer. The pipeline that trains,
evaluates and saves a checkpoint is :func:`fbnt_ompl.pipeline.train_and_save`."""
