# Issue 24 lead: the wall-normal term (train.wall_normal) at weight 1, ten times the source's ratio to
# the Eikonal loss.
#   python benchmarks/field_suite.py --name wall_normal_1 --config benchmarks/configs/wall_normal_1.yaml
train:
  wall_normal:
    weight: 1.0
