# Small sweep over scenario (a) used by tests/test_sweep_runners.py (local pool vs Dask LocalCluster):
# 3 table heights x 4 push forces = 12 cases for the 50th-percentile man; at the base table height
# (0.75 m) the reach needs support (left foot on the box and/or left hand on the table), at 1.0 m
# and 1.1 m it does not.
name: a_small
description: Scenario (a) for three table heights and four forward push forces.
base: ../a_reach_over_box.yaml
dimensions:
  table_height_m:
    reference: 0.75
    moves: [environment.table.offset_z_m, task.target.offset_z_m]
force_direction: [1, 0, 0]
factors:
  - {name: table_height_m, values: [0.75, 1.0, 1.1]}
  - {name: push_N, set: task.force.magnitude_N, values: [0, 20, 40, 60]}
design: {kind: grid}
report: {x: table_height_m}
