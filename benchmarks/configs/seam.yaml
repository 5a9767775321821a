# Issue 24 lead: the default field plus the seam-agreement penalty (TrainConfig.seam_weight); the choice of the
# weight is in benchmarks/README.md (issue 24).
#   python benchmarks/field_suite.py --name seam --config benchmarks/configs/seam.yaml
# Measured against the defaults without the wall-normal term (its results were made so): the term stays off here.
train:
  seam_weight: 0.01
  wall_normal_weight: 0.0
