# Issue 24 lead: the default field plus the seam-agreement penalty (train.seam); the choice of the
# weight is in benchmarks/README.md ("Loss terms", "Seam agreement").
#   python benchmarks/field_suite.py --name seam --config benchmarks/configs/seam.yaml
# Measured against the defaults without the wall-normal term (its results were made so): the term stays off here.
train:
  seam:
    weight: 0.01
  wall_normal:
    weight: 0.0
