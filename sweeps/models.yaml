# The shipped checkpoints in models/: FB-NTFields' default training (seed 0) on every shipped map, each saved
# with its subgoal graph and its 100-query report (models/MAP.train.txt), as `fbnt-ompl train MAP -o
# models/MAP.pt` makes them. Longest trainings first, so two workers finish together.
#
#   fbnt-ompl sweep sweeps/models.yaml                          # local Ray, one task per core
#   fbnt-ompl sweep sweeps/models.yaml --address HEAD:6379   # on a node of a Ray cluster
#   fbnt-ompl sweep sweeps/models.yaml --maps small_house,depot     # some maps only
name: models
out: ../sweep_out/models
train:
  maps: [den520d, room-64-64-8, willow_garage, atkinson_1f, building_31, depot, auburn, small_house,
         smoothers_world, cabin, calavo, dalcour, badger, hercules, kerrtown, aloha, foyil, chireno, two_storey]
  seeds: [0]
  configs:
    default: {}
  report_queries: 100
  output: ../models/{map}.pt
