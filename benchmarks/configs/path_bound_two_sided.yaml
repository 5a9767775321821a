# Issue 24 lead: path_bound_chains.yaml plus the lower path bound (TrainConfig.path_bound_lower): T between 0.9
# and 1 times the travel time along the refined paths.
#   python benchmarks/field_suite.py --name path_bound_two_sided --config benchmarks/configs/path_bound_two_sided.yaml
# Measured against the defaults without the wall-normal term (its results were made so): the term stays off here.
train:
  path_bound_weight: 1.0
  path_bound_chains: 128
  path_bound_lower: 0.9
  wall_normal_weight: 0.0
