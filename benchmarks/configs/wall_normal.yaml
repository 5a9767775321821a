# Issue 24 lead: the wall-normal term of TD-NTFields (TrainConfig.wall_normal_weight): inside the slow band along
# walls, -grad T is turned away from the nearest obstacle.
#   python benchmarks/field_suite.py --name wall_normal --config benchmarks/configs/wall_normal.yaml
train:
  wall_normal_weight: 0.1
