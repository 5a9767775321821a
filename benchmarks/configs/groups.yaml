# Issue 24 lead: the grouped time generator (ModelConfig.groups; TD-NTFields' l1 of l-infinity): T sums the smooth
# maxima of 8 groups of 4 embedding coordinates instead of one smooth maximum of all 32.
#   python benchmarks/field_suite.py --name groups --config benchmarks/configs/groups.yaml
# Measured against the defaults without the wall-normal term (its results were made so): the term stays off here.
model:
  groups: 8
train:
  wall_normal:
    weight: 0.0
