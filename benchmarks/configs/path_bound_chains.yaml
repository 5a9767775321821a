# Issue 24 lead: the path upper bound, also along the planner's paths of the mining queries the descent did not
# solve (TrainConfig.path_bound_chains: subgoal chains through the current field's graph, fallback, following).
#   python benchmarks/field_suite.py --name path_bound_chains --config benchmarks/configs/path_bound_chains.yaml
# Measured against the defaults without the wall-normal term (its results were made so): the term stays off here.
train:
  path_bound_weight: 1.0
  path_bound_chains: 128
  wall_normal_weight: 0.0
