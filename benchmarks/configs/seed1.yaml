# The defaults without the wall-normal term, with another seed (initial weights, frequencies, pairs, mining): the
# seed spread that a lead's change on one training per map is read against.
model:
  seed: 1
train:
  seed: 1
  wall_normal:
    weight: 0.0
