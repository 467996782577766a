# yaml-language-server: $schema=scenario.schema.json
# Fortini et al. (seed 004), sec. III-A: polishing a board with the right hand, exerting a
# constant 20 N on the board, with the board in 4 positions/orientations (one per variant).
# The paper gives no dimensions of the placements (its Fig. 6 shows four postures in the
# sagittal plane); the four below are assumed: low horizontal, waist-high horizontal, vertical in
# front of the chest, inclined 45 deg overhead. Board: 0.40 x 0.30 x 0.02 m (meshes/f_board.stl,
# centred at its origin, top face normal +z in the file), in front of the right shoulder (y = -0.17 m).
# Task per placement, with n the board's outward normal (placement rotation applied to +z):
#   target   = board centre + (0.01 m half thickness + 0.08 m polisher height) * n, palm z_axis = -n
#   force_N  = -20 N * n  (the force the hand exerts ON the board, through the polisher)
# The 2.5 kg polisher's weight is not modelled (it would add (0, 0, +24.5) N to force_N: the hand
# also holds the tool up).
name: f_polishing_board
description: >-
  Right-hand polishing with a 20 N push into a board placed in four ways (variants p1-p4); the
  scenario as written is p2 (waist-high horizontal board).
manikin: {sex: male, percentile: 50}
stance: {both_feet: true, root_foot: r}
environment:
  - {file: meshes/f_board.stl, name: board, placement: {translation_m: [0.40, -0.17, 0.95], rotation_deg: [0, 0, 0]}}
task:
  end_effector: r_palm
  target: {position_m: [0.40, -0.17, 1.04], z_axis: [0, 0, -1]}
  force_N: [0, 0, -20]
selection:
  support_sites: [l_palm]
variants:
  - name: p1_low_horizontal
    description: horizontal board at 0.55 m (knee to thigh height), 0.45 m ahead
    environment: {board: {placement: {translation_m: [0.45, -0.17, 0.55], rotation_deg: [0, 0, 0]}}}
    task: {target: {position_m: [0.45, -0.17, 0.64], z_axis: [0, 0, -1]}, force_N: [0, 0, -20]}
  - name: p2_waist_horizontal
    description: horizontal board at 0.95 m (waist height), 0.40 m ahead
    environment: {board: {placement: {translation_m: [0.40, -0.17, 0.95], rotation_deg: [0, 0, 0]}}}
    task: {target: {position_m: [0.40, -0.17, 1.04], z_axis: [0, 0, -1]}, force_N: [0, 0, -20]}
  - name: p3_vertical_front
    description: vertical board facing the manikin, centre 1.20 m high, 0.55 m ahead (normal -x)
    environment: {board: {placement: {translation_m: [0.55, -0.17, 1.20], rotation_deg: [0, -90, 0]}}}
    task: {target: {position_m: [0.46, -0.17, 1.20], z_axis: [1, 0, 0]}, force_N: [20, 0, 0]}
  - name: p4_overhead_inclined
    description: board inclined 45 deg overhead, centre 1.65 m high, facing down and back (normal (-1, 0, -1)/sqrt 2)
    environment: {board: {placement: {translation_m: [0.40, -0.17, 1.65], rotation_deg: [0, -135, 0]}}}
    task: {target: {position_m: [0.3364, -0.17, 1.5864], z_axis: [0.70710678, 0, 0.70710678]},
           force_N: [14.1421, 0, 14.1421]}
