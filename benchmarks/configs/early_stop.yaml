# A training-cost lead (issue 38): the defaults, stopped once the held-out loss (4,000 pairs of their own stream,
# after every epoch) has not fallen by 2 % for 5 epochs, not before half of the training: the rule that stopped the
# recorded default trainings earliest (python benchmarks/early_stop.py benchmarks/results/field_suite/held_out).
#   python benchmarks/field_suite.py --name early_stop --config benchmarks/configs/early_stop.yaml
train:
  wall_normal:
    weight: 0.1
  early_stop:
    pairs: 4000
    patience: 5
    min_delta: 0.02
    start: 0.5
