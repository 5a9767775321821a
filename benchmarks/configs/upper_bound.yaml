# Issue 24 lead: the default field plus the sight-line upper bound (train.upper_bound).
#   python benchmarks/field_suite.py --name upper_bound --config benchmarks/configs/upper_bound.yaml
# Measured against the defaults without the wall-normal term (its results were made so): the term stays off here.
train:
  upper_bound:
    weight: 1.0
  wall_normal:
    weight: 0.0
