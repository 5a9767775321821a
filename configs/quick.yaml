# A field in a fifth of the default training's time: the defaults with 40 epochs instead of 200 and a learning rate
# of 1e-2 (to 1e-3) instead of 3e-3 (to 3e-4); every schedule (warm-up, progressive speed, TD and mining starts)
# follows the fraction of the steps, as in the defaults. Train with
#   fbnt-ompl train MAP -o MODEL.pt --config configs/quick.yaml
# Measured on the ten suite maps against the defaults (benchmarks/README.md, "Training cost", "A fifth of the
# epochs at a higher learning rate"): 0.10-0.21x the CPU seconds; the planner's success and its paths' travel time
# against FMM's path held; the field's own descent, eq. 9 alone and T lower on the harder maps. Not the default for
# that reason.
train:
  epochs: 40
  lr: 0.01
  lr_final: 0.001
