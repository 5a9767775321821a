# Issue 24 lead: the default field plus the sight-line upper bound (TrainConfig.upper_bound_weight).
#   python benchmarks/field_suite.py --name upper_bound --config benchmarks/configs/upper_bound.yaml
train:
  upper_bound_weight: 1.0
