# Issue 24 lead: a coarse level under the 3 m subdomains (DecompositionConfig.coarse_width; FBPINNs' multilevel
# decomposition): 12 m subdomains with encoders of the same size, their blended embedding added to the fine one.
#   python benchmarks/field_suite.py --name coarse --config benchmarks/configs/coarse.yaml
# Measured against the defaults without the wall-normal term (its results were made so): the term stays off here.
decomposition:
  coarse_width: 12.0
train:
  wall_normal:
    weight: 0.0
