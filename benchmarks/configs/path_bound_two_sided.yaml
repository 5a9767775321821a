# Issue 24 lead: path_bound_chains.yaml plus the lower path bound (train.path_bound.lower): T between 0.9
# and 1 times the travel time along the refined paths.
#   python benchmarks/field_suite.py --name path_bound_two_sided --config benchmarks/configs/path_bound_two_sided.yaml
# Measured against the defaults without the wall-normal term (its results were made so): the term stays off here.
train:
  path_bound:
    weight: 1.0
    chains: 128
    lower: 0.9
  wall_normal:
    weight: 0.0
