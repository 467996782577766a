# yaml-language-server: $schema=../scenario.schema.json
# Base scenario of the small test sweep (tests/test_sweep*.py): a right-palm reach in free space,
# no workstation (one three-stage solve per case, well under a second).
name: free_reach
description: >-
  Right-palm reach, palm down, 0.55 m in front of the right foot at 1.0 m height; no environment.
manikin: {sex: male, percentile: 50}
stance: {both_feet: true, root_foot: r}
task:
  end_effector: r_palm
  target: {position_m: [0.55, -0.15, 1.0], z_axis: [0, 0, -1]}
  force_N: [0, 0, 0]
