# Issue 24's lead that became a default: the wall-normal term of TD-NTFields (train.wall_normal):
# inside the slow band along walls, -grad T is turned away from the nearest obstacle. This file sets what the
# defaults set; the defaults' suite tables are its results (benchmarks/results/field_suite/wall_normal/).
#   python benchmarks/field_suite.py --name wall_normal --config benchmarks/configs/wall_normal.yaml
train:
  wall_normal:
    weight: 0.1
