# The defaults with the held-out loss recorded after every epoch (train.early_stop.pairs; a stream of its own, so
# the weights are those of the defaults), to see where it stops falling. Issue 38's early-stop lead.
#   python benchmarks/field_suite.py --name held_out --config benchmarks/configs/held_out.yaml
train:
  wall_normal:
    weight: 0.1
  early_stop:
    pairs: 4000
