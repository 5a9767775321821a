# Paper-faithful FB-NTFields (Liu et al., arXiv 2506.12742): the loss of eq. 8 alone, pairs drawn only from the
# map's free space and its distance to obstacles, no additions of this project. Train with
#   fbnt-ompl train MAP -o MODEL.pt --config configs/paper.yaml
# What the defaults add (each switchable, measured in benchmarks/README.md): the inverse form of the Eikonal
# residual, the Euclidean lower bound, the progressive speed, descent-mined pairs, the temporal-difference term, the
# wall-normal term and the training budget that grows with the free area.
train:
  progressive_start: 1.0
  pairs_per_m2: 0.0
  mining:
    fraction: 0.0
  eikonal:
    form: paper
  lower_bound:
    weight: 0.0
  td:
    weight: 0.0
  wall_normal:
    weight: 0.0
