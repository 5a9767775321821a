# Issue 38, the schedule lead between configs/quick.yaml and the defaults: 80 epochs (two fifths of the default's
# 200) at quick's learning rate (1e-2 to 1e-3); every schedule follows the fraction of the steps.
#   python benchmarks/field_suite.py --name quick80 --config benchmarks/configs/quick80.yaml
train:
  epochs: 80
  lr: 0.01
  lr_final: 0.001
