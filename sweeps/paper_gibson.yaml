# The paper's Gibson-like comparison (python benchmarks/paper_tables.py gibson prints its table): the ten
# generated homes, six planners, 200 seeded queries each, through ompl.tools.Benchmark. FB-NTFields is the shipped
# field (models/MAP.pt, sweeps/models.yaml); NTFields and P-NTFields are trained here for 120 CPU seconds each
# (the same compute on every map). Results: benchmarks/results/gibson/MAP/ (Planner Arena databases, summary).
#
#   fbnt-ompl sweep sweeps/paper_gibson.yaml                      # local Ray, one task per core
#   fbnt-ompl sweep sweeps/paper_gibson.yaml --address HEAD:6379   # on a node of a Ray cluster
name: paper_gibson
out: ../sweep_out/paper_gibson
train:
  maps: [auburn, calavo, chireno, kerrtown, badger, hercules, dalcour, foyil, cabin, aloha]
  seeds: [0]
  configs:
    ntf_b120: {method: ntfields, time_budget: 120}
    pntf_b120: {method: pntfields, time_budget: 120}
  report_queries: 100
  output: ../sweep_out/paper_fields/{config}/{map}.pt
bench:
  maps: [auburn, calavo, chireno, kerrtown, badger, hercules, dalcour, foyil, cabin, aloha]
  planners: fbnt,ntfields,pntfields,rrtconnect,lazyprm,fmm
  queries: 200
  seed: 0
  time_limit: 10
  shard_size: 50
  models: ["../models/{map}.pt", ntf_b120, pntf_b120]
  output: ../benchmarks/results/gibson/{map}
