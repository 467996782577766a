# yaml-language-server: $schema=scenario.schema.json
# Selvan & Sen 2023, sec. 4.2, Fig. 12a: assisted sitting on a chair with arm-rests.
# Sitting is a reach task of the pelvis: the pelvis_seat site reaches the seat; support is needed
# when the knee effort of the unsupported sit is too high; the arm-rest tops are the supports.
# Meshes: environments/make_meshes.py (chair_c, C_TARGET). The chair file is a CAD-style export in
# millimetres with +Y up, hence units: mm, up: Y.
name: c_chair_armrests
description: >-
  Sitting down on a chair behind the manikin (seat top 0.45 m, 0.45 x 0.45 m) with arm-rests whose
  tops are at 0.67 m; the hands can take support on the arm-rests.
manikin: {sex: male, percentile: 50}
stance: {both_feet: true, root_foot: r}
environment:
  - {file: meshes/c_chair.glb, name: chair, units: mm, up: Y, mu: 0.6}
task:
  end_effector: pelvis_seat
  # z_axis is the site's outward normal: it points into the seat, i.e. opposite the seat normal (0, 0, 1)
  target: {position_m: [-0.40, 0.0, 0.45], z_axis: [0, 0, -1]}
selection:
  support_sites: [l_palm, r_palm]
options:
  weights: {preset: symmetric}
