# yaml-language-server: $schema=scenario.schema.json
# Selvan & Sen 2023, sec. 4.2, Fig. 12b: sitting on a box with a horizontal cylindrical bar in front.
# Meshes: environments/make_meshes.py (D_BOX, D_BAR, D_TARGET).
name: d_box_with_bar
description: >-
  Sitting down on a 0.45 m high box behind the manikin; a horizontal bar (tessellated cylinder,
  radius 0.02 m, 32 sections, axis along y at x = 0.30 m, z = 0.80 m, 0.80 m long) on two posts in
  front offers cylindrical support for the hands.
manikin: {sex: male, percentile: 50}
stance: {both_feet: true, root_foot: r}
environment:
  - {file: meshes/d_box_seat.stl, name: box, mu: 0.6}
  - {file: meshes/d_bar.ply, name: bar, mu: 0.8}
  - {file: meshes/d_bar_posts.off, name: bar_posts}
task:
  end_effector: pelvis_seat
  target: {position_m: [-0.40, 0.0, 0.45], z_axis: [0, 0, -1]}
selection:
  support_sites: [l_palm, r_palm]
options:
  weights: {preset: symmetric}
