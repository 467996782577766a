# Small sweep used by the tests: 3 manikins x 2 target heights x 2 push forces = 12 cases of a
# reach in free space (environments/sweeps/free_reach.yaml; no workstation, so each case is one
# three-stage solve). Run: dhm-posture sweep environments/sweeps/small_free_reach.yaml
name: small_free_reach
description: Free-space reach; how manikin size, target height and a forward push change the effort.
base: free_reach.yaml
dimensions:
  target_height_m:
    description: height of the reach target above the floor
    reference: 1.0
    moves: [task.target.offset_z_m]
force_direction: [1, 0, 0]
factors:
  - {name: manikin, values: [5F, 50M, 95M]}
  - {name: target_height_m, values: [0.9, 1.1]}
  - {name: push_N, set: task.force.magnitude_N, values: [0, 40]}
design: {kind: grid}
report: {x: target_height_m, group: manikin}
