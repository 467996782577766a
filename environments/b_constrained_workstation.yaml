# yaml-language-server: $schema=scenario.schema.json
# Selvan & Sen 2023, sec. 4.1, Fig. 11: reach into a workstation enclosed by vertical panels.
# Meshes: environments/make_meshes.py (workstation_b, B_TARGET).
name: b_constrained_workstation
description: >-
  Right-palm reach to an object on the work surface (z = 0.90 m) inside an enclosure: a front
  panel (manikin-side face at x = 0.45 m, top edge 1.05 m) below the opening, side panels at
  y = +/-0.50 m and a back panel. The left hand can take support on the vertical front face at its
  top, bottom or side edges (Fig. 11 a-c) or on horizontal faces.
manikin: {sex: male, percentile: 50}
stance: {both_feet: true, root_foot: r}
environment:
  # one GLB with named nodes -> objects workstation/panel_front, workstation/worktop, ...
  - {file: meshes/b_workstation.glb, name: workstation, units: m, up: Z, mu: 0.5}
task:
  end_effector: r_palm
  target: {position_m: [0.85, -0.15, 0.95], z_axis: [0, 0, -1]}
selection:
  support_sites: [l_palm, l_sole]
