# Paper-faithful FB-NTFields (Liu et al., arXiv 2506.12742): the loss of eq. 8 alone, pairs drawn only from the
# map's free space and its distance to obstacles, no additions of this project. Train with
#   fbnt-ompl train MAP -o MODEL.pt --config configs/paper.yaml
# What the defaults add (each switchable, measured in benchmarks/README_field.md and benchmarks/README.md): the
# inverse loss form, the Euclidean lower bound, the progressive speed, descent-mined pairs, the temporal-difference
# term, the wall-normal term and the training budget that grows with the free area.
train:
  loss: paper
  lower_bound_weight: 0.0
  progressive_start: 1.0
  mine_fraction: 0.0
  td_weight: 0.0
  pairs_per_m2: 0.0
  wall_normal_weight: 0.0
