# The paper's real-world comparison (python benchmarks/paper_tables.py realworld prints its table): Willow
# Garage and the depot, six planners, 200 seeded queries each, through ompl.tools.Benchmark. FB-NTFields is the shipped
# field (models/MAP.pt, sweeps/models.yaml); NTFields and P-NTFields are trained here for 300 CPU seconds each
# (the same compute on every map). Results: benchmarks/results/realworld/MAP/ (Planner Arena databases, summary).
#
#   fbnt-ompl sweep sweeps/paper_realworld.yaml                      # local Ray, one task per core
#   fbnt-ompl sweep sweeps/paper_realworld.yaml --address HEAD:6379   # on a node of a Ray cluster
name: paper_realworld
out: ../sweep_out/paper_realworld
train:
  maps: [willow_garage, depot]
  seeds: [0]
  configs:
    ntf_b300: {method: ntfields, time_budget: 300}
    pntf_b300: {method: pntfields, time_budget: 300}
  report_queries: 100
  output: ../sweep_out/paper_fields/{config}/{map}.pt
bench:
  maps: [willow_garage, depot]
  planners: fbnt,ntfields,pntfields,rrtconnect,lazyprm,fmm
  queries: 200
  seed: 0
  time_limit: 10
  shard_size: 50
  models: ["../models/{map}.pt", ntf_b300, pntf_b300]
  output: ../benchmarks/results/realworld/{map}
