# Issue 24 lead: the path upper bound, also along the planner's paths of the mining queries the descent did not
# solve (train.path_bound.chains: subgoal chains through the current field's graph, fallback, following).
#   python benchmarks/field_suite.py --name path_bound_chains --config benchmarks/configs/path_bound_chains.yaml
# Measured against the defaults without the wall-normal term (its results were made so): the term stays off here.
train:
  path_bound:
    weight: 1.0
    chains: 128
  wall_normal:
    weight: 0.0
