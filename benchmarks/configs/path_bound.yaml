# Issue 24 lead: the default field plus the path upper bound (train.path_bound): pairs along the
# mining rounds' refined descents, bounded by the travel time along the path between them.
#   python benchmarks/field_suite.py --name path_bound --config benchmarks/configs/path_bound.yaml
# Measured against the defaults without the wall-normal term (its results were made so): the term stays off here.
train:
  path_bound:
    weight: 1.0
  wall_normal:
    weight: 0.0
