# Issue 38 lead: the default training with a fifth of its epochs (40 instead of 200; every schedule follows the
# fraction of the steps, so warm-up, progressive speed, TD and mining start at the same fractions).
#   python benchmarks/field_suite.py --name epochs40 --config benchmarks/configs/epochs40.yaml
train:
  epochs: 40
