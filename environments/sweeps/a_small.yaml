# Small sweep over scenario (a) used by tests/test_sweep_run.py (local pool vs Dask LocalCluster):
# 2 manikins x 2 table heights x 3 push forces = 12 cases; at the base table height (0.75 m) the
# reach needs support (left foot on the box and/or left hand on the table), at 1.0 m it does not.
name: a_small
description: Scenario (a) for two manikins, two table heights and three forward push forces.
base: ../a_reach_over_box.yaml
dimensions:
  table_height_m:
    reference: 0.75
    moves: [environment.table.offset_z_m, task.target.offset_z_m]
force_direction: [1, 0, 0]
factors:
  - {name: manikin, values: [50M, 95M]}
  - {name: table_height_m, values: [0.75, 1.0]}
  - {name: push_N, set: task.force.magnitude_N, values: [0, 25, 50]}
design: {kind: grid}
report: {x: table_height_m, group: manikin}
