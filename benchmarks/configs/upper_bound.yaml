# Issue 24 lead: the default field plus the sight-line upper bound (TrainConfig.upper_bound_weight).
#   python benchmarks/field_suite.py --name upper_bound --config benchmarks/configs/upper_bound.yaml
# Measured against the defaults without the wall-normal term (its results were made so): the term stays off here.
train:
  upper_bound_weight: 1.0
  wall_normal_weight: 0.0
