# Sweep over scenario (a) (environments/a_reach_over_box.yaml, Selvan & Sen 2023 Fig. 9):
# "for 5th-percentile women to 95th-percentile men, at table heights 0.7-1.1 m and push forces
# 20-80 N, which postures and supports result, and where does effort become high?"
# 6 manikins x 5 table heights x 3 push forces = 90 cases.
# Run:    dhm-posture sweep environments/sweeps/a_percentile_table_push.yaml
# Plots:  dhm-posture sweep-report results/sweeps/a_percentile_table_push-<hash>
name: a_percentile_table_push
description: >-
  Reach over the floor box to the object on the table while pushing it forward (+x), for six
  manikins, five table heights and three push forces.
base: ../a_reach_over_box.yaml
dimensions:
  table_height_m:
    description: height of the table top; the object to reach (0.03 m above the top) moves with it
    reference: 0.75                       # the table top of the base scenario [m]
    moves: [environment.table.offset_z_m, task.target.offset_z_m]
force_direction: [1, 0, 0]                # the push: forward, along world +x
factors:
  - {name: manikin, values: [5F, 50F, 95F, 5M, 50M, 95M]}
  - {name: table_height_m, low: 0.70, high: 1.10, steps: 5}
  - {name: push_N, set: task.force.magnitude_N, values: [20, 50, 80]}
design: {kind: grid}
report: {x: table_height_m, group: manikin}
