# Issue 24 lead: the default field plus the path upper bound (TrainConfig.path_bound_weight): pairs along the
# mining rounds' refined descents, bounded by the travel time along the path between them.
#   python benchmarks/field_suite.py --name path_bound --config benchmarks/configs/path_bound.yaml
# Measured against the defaults without the wall-normal term (its results were made so): the term stays off here.
train:
  path_bound_weight: 1.0
  wall_normal_weight: 0.0
