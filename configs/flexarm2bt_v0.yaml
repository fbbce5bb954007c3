# Default arm and environment of FlexArm2BT-v0 (bending + torsion, space-frame element).
#
# A lab-scale version of the paper's Table 3 arm made physically consistent (as in
# paper_table3_consistent.yaml: one material, aluminium, with Iy, Iz, J computed from the
# rectangles, thin side in the plane of motion), plus an elbow motor and a small payload, moving
# in a HORIZONTAL plane with gravity along -Z (out of plane). Link 2's weight then twists link 1
# whenever theta2 != 0, which tilts link 2 out of the plane: torsion matters.
#
# Numbers this file produces (computed with the project's model; see tests/test_env.py):
# - masses: link 1 0.216 kg, link 2 0.105 kg, elbow motor 0.25 kg, payload 0.05 kg.
# - link modes kept (coupled basis, Hz): link 1 in-plane 3.0, 19.4, out-of-plane 30.9, torsion
#   111.3; link 2 in-plane 2.9, 23.8, 72.5, torsion 82.4. The coupled arm with the joints held,
#   stretched out: 2.2, 6.1, 24.3, 30.9, 37.3, 74.3, 75.2, 140.1 Hz.
# - static sag under gravity, joints held at theta2 = 90 deg: link-1 twist 0.012 rad, tip B
#   6.2 mm below the plane (0.6 % of the reach); small-deformation model well within validity.
# - RK8 substeps: 4 a 10 ms period (automatic: omega h <= 2.5 for the fastest mode, 140.1 Hz,
#   link 1's torsion with link 2 straight; no elbow angle has a faster one).
# Sources: "paper" = Table 3; "assumption" = our choice for a lab-scale arm; "derived" = computed.
name: flexarm2bt_v0
description: >-
  FlexArm2BT-v0 default arm: paper Table 3 geometry in aluminium with section-derived
  properties, a 0.25 kg elbow motor and a 50 g payload, horizontal plane of motion with gravity
  out of plane, 1-4 % Rayleigh damping, 8 modes (space frame, modal reduction).
links:
  - length: 0.5          # paper (Table 3)
    E: 7.0e+10           # assumption: aluminium (the E implied by the paper's EI)
    G: 2.6e+10           # assumption: aluminium
    rho: 2700.0          # assumption: aluminium
    section: {b: 0.004, h: 0.04}      # paper: 4 cm x 4 mm, thin side in plane (EIz = 14.93 N m^2)
  - length: 0.5          # paper (Table 3)
    E: 7.0e+10           # assumption: aluminium
    G: 2.6e+10           # assumption: aluminium
    rho: 2700.0          # assumption: aluminium
    section: {b: 0.0015, h: 0.0517}   # paper: 5.17 cm x 1.5 mm, thin side in plane (EIz = 1.017)
hubs:
  # assumption: joint-1 hub (motor flange) with 5e-3 kg m^2 about the joint axis, the reflected
  # rotor inertia of a geared motor; its mass sits on the fixed joint axis and does not matter.
  - {mass: 0.0, inertia: [0.0, 0.0, 5.0e-3]}
  # assumption: elbow motor, 0.25 kg, a 4 cm cylinder (~5e-5 kg m^2 about its own axes) with
  # 2e-3 kg m^2 of reflected rotor inertia about the joint axis.
  - {mass: 0.25, inertia: [5.0e-5, 5.0e-5, 2.0e-3]}
payload: {mass: 0.05, inertia: [2.0e-6, 2.0e-6, 2.0e-6]}   # assumption: a 50 g tip mass
gravity: [0.0, 0.0, -9.81]           # assumption: horizontal arm, gravity out of the plane
damping:
  # assumption: Rayleigh damping, alpha M + beta K on each link's elastic block. With the joints
  # held and the arm stretched out this gives damping ratios 1.8, 4.2, 1.0, 0.6, 3.0, 1.6, 1.5,
  # 2.7 % on the eight modes above (the torsion-dominated 7 Hz mode at theta2 = 90 deg: 0.1 %).
  # Kelvin-Voigt (eta K) alone would give the 100-700 Hz modes damping ratios above 1: stiff
  # real eigenvalues that would cost the fixed-step integrator many more substeps.
  kelvin_voigt: 0.0
  rayleigh_alpha: 1.5    # [1/s]
  rayleigh_beta: 6.0e-5  # [s]
discretization:
  element: space         # paper (Table 3): bending in both planes and torsion
  elements_per_link: 5   # kept modes within 0.03 % of 20 elements (link-2 torsion 0.3 %)
  axial: false           # assumption: near-inextensible links
  # assumption: 8 elastic coordinates, link 2 trading its out-of-plane mode for a third
  # in-plane one, in the coupled basis (docs/model_reduction.md: no spurious stiff mode)
  modes:
    - {inplane: 2, outplane: 1, torsion: 1, axial: 0}   # link 1
    - {inplane: 3, outplane: 0, torsion: 1, axial: 0}   # link 2
  basis: coupled

# Environment settings (task, control period, torque limits, reward weights, termination, ...):
# any field of flexarm_env.envs.settings.EnvSettings, whose defaults (the values this arm was
# sized for, e.g. torque limits of 1.25 and 0.3 N m) are stated there and nowhere else.
env: {}
