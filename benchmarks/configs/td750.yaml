# A training-cost lead (issue 38): half the TD term's rollout pairs per step (train.td.pairs 1500 -> 750), the rest
# the defaults. The TD term is about 40 % of a step (benchmarks/README.md, "Training cost").
#   python benchmarks/field_suite.py --name td750 --config benchmarks/configs/td750.yaml
train:
  wall_normal:
    weight: 0.1
  td:
    pairs: 750
