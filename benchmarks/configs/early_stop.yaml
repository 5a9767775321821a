# A training-cost lead (issue 38): the defaults, stopped once the held-out loss (4,000 pairs of their own stream,
# after every epoch) has not fallen by 1 % for 10 epochs, not before half of the training.
#   python benchmarks/field_suite.py --name early_stop --config benchmarks/configs/early_stop.yaml
train:
  wall_normal:
    weight: 0.1
  early_stop:
    pairs: 4000
    patience: 10
    min_delta: 0.01
    start: 0.5
