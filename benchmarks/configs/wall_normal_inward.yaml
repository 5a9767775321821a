# Issue 24 lead: the one-sided wall-normal term (train.wall_normal.inward) at weight 1: inside the slow band
# only a descent heading into the nearest wall is penalised.
#   python benchmarks/field_suite.py --name wall_normal_inward --config benchmarks/configs/wall_normal_inward.yaml
train:
  wall_normal:
    weight: 1.0
    inward: true
