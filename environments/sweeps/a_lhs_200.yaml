# Latin-hypercube sweep of scenario (a): 200 samples of manikin (6 levels), table height
# (0.70-1.10 m, continuous) and forward push (20-80 N, continuous), seeded.
# benchmarks/bench_sweep.py times it (goal: <= 2 min on a 2-core machine).
# Run: dhm-posture sweep environments/sweeps/a_lhs_200.yaml
name: a_lhs_200
description: Scenario (a) over manikins, table heights and push forces; 200 Latin-hypercube samples.
base: ../a_reach_over_box.yaml
dimensions:
  table_height_m:
    description: height of the table top; the object to reach moves with it
    reference: 0.75
    moves: [environment.table.offset_z_m, task.target.offset_z_m]
force_direction: [1, 0, 0]
factors:
  - {name: manikin, values: [5F, 50F, 95F, 5M, 50M, 95M]}
  - {name: table_height_m, low: 0.70, high: 1.10}
  - {name: push_N, set: task.force.magnitude_N, low: 20, high: 80}
design: {kind: lhs, samples: 200, seed: 1, round_digits: 4}
report: {x: table_height_m, group: manikin}
