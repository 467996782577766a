# yaml-language-server: $schema=scenario.schema.json
# De Magistris et al. (seed 000), sec. 2.3-2.6: insert-fitting workstation.
# - table top at 90 % of the standing elbow height (CEN 2008): elbow-joint height of the
#   50th-percentile male manikin 1.1724 m -> table top 1.0552 m (computed in make_meshes.py);
# - a row of ten insert supports (wedges, faces at 45 deg in the sagittal plane, looking up and
#   back at the operator), 0.10 m apart along y (room for the hand between them), centred at y = -0.10 m; only the six central ones
#   (insert_03 .. insert_08) were analysed in the paper; they are the variants below;
# - fingered insertion force: Fx = -25 N, Fy = -60 N, Fz = 55 N (sec. 2.6), measured by the
#   AMTI force platform under the supports, i.e. the force the hand exerts ON the workstation.
#   The paper does not state its axes. Taken as the AMTI platform convention: z down into the
#   plate (a push down reads Fz > 0), y along the sagittal axis pointing back at the operator,
#   x = y cross z pointing to the operator's right. In our world frame (X forward, Y left, Z up):
#     X = -Fy = +60 N,  Y = -Fx = +25 N,  Z = -Fz = -55 N  ->  force_N = [60, 25, -55] (85 N).
#   Check: its sagittal part (60 forward, 55 down) is 42.5 deg below horizontal, close to the
#   45-deg support faces it pushes onto; the opposite reading (pull back, lift) would not push.
name: e_insert_fitting
description: >-
  Right-palm push of an insert onto a 45-degree support on a table at 90 % of elbow height, with
  the measured fingered-insertion force converted to the world frame (60, 25, -55) N.
manikin: {sex: male, percentile: 50}
stance: {both_feet: true, root_foot: r}
environment:
  - {file: meshes/e_table.stl, name: table}
  # ten named nodes -> objects inserts/insert_01 (leftmost, y = +0.35 m) .. inserts/insert_10 (y = -0.55 m)
  - {file: meshes/e_inserts.glb, name: inserts}
task:
  end_effector: r_palm
  # centre of the 45-deg face of insert_06 (in front of the right shoulder); the palm's outward
  # normal points into the face
  target: {position_m: [0.375, -0.15, 1.0802], z_axis: [0.70710678, 0, -0.70710678]}
  force_N: [60, 25, -55]
selection:
  support_sites: [l_palm]
variants:
  - {name: insert_03, task: {target: {position_m: [0.375, 0.15, 1.0802]}}}
  - {name: insert_04, task: {target: {position_m: [0.375, 0.05, 1.0802]}}}
  - {name: insert_05, task: {target: {position_m: [0.375, -0.05, 1.0802]}}}
  - {name: insert_06, task: {target: {position_m: [0.375, -0.15, 1.0802]}}}
  - {name: insert_07, task: {target: {position_m: [0.375, -0.25, 1.0802]}}}
  - {name: insert_08, task: {target: {position_m: [0.375, -0.35, 1.0802]}}}
