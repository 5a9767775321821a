# The shipped defaults with another seed (initial weights, frequencies, pairs, mining): the seed spread that any
# lead's change on one training per map is read against.
model:
  seed: 1
train:
  seed: 1
