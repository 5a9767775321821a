# Willow Garage (1,092 m^2 free, 7x the small house): larger subdomains and 3x the pairs per epoch,
# so each square metre sees about half the pairs the house gets with the defaults (about 13 min on one core).
decomposition:
  target_width: 4.5
train:
  pairs_per_epoch: 120000
