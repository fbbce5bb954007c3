# Default arm and environment of FlexArm2B-v0: the FlexArm2BT-v0 arm (configs/flexarm2bt_v0.yaml,
# which documents every value) with the plane-frame element, i.e. in-plane bending only. Everything
# but `name`, `description` and `discretization` must stay equal to flexarm2bt_v0.yaml (a test
# checks it). Gravity is kept along -Z: the plane model has no out-of-plane coordinates, so it
# neither sags nor twists, which is the point of comparison with FlexArm2BT-v0.
#
# Numbers (computed with the project's model): link modes kept (coupled basis, Hz): link 1
# in-plane 3.0, 19.3; link 2 in-plane 2.9, 23.8; the coupled arm with the joints held, stretched
# out: 2.2, 6.1, 24.3, 37.2 Hz. RK8 substeps: 2 a 10 ms period (the free-joint arm's fastest
# mode, 67.7 Hz, at omega h <= 2.5).
name: flexarm2b_v0
description: >-
  FlexArm2B-v0 default arm: the FlexArm2BT-v0 arm (paper Table 3 geometry in aluminium, elbow
  motor, payload, horizontal plane) with the plane-frame element, in-plane bending only.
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
  # held and the arm stretched out this gives damping ratios 1.8, 4.1, 1.0, 0.6, 3.4, 1.5, 2.7,
  # 3.4 % on the eight modes above (the torsion-dominated 7 Hz mode at theta2 = 90 deg: 0.1 %).
  # Kelvin-Voigt (eta K) alone would give the 100-700 Hz modes damping ratios above 1: stiff
  # real eigenvalues that would cost the fixed-step integrator many more substeps.
  kelvin_voigt: 0.0
  rayleigh_alpha: 1.5    # [1/s]
  rayleigh_beta: 6.0e-5  # [s]
discretization:
  element: plane         # bending in the plane of motion only
  elements_per_link: 5   # kept modes within 0.03 % of 20 elements (link-2 torsion 0.3 %)
  axial: false           # assumption: near-inextensible links
  modes: {inplane: 2, outplane: 0, torsion: 0, axial: 0}   # 4 elastic coordinates
  basis: coupled         # the arm's modes over elbow angles (docs/model_reduction.md)

# Environment settings (task, control period, torque limits, reward weights, termination, ...):
# any field of flexarm_env.envs.settings.EnvSettings, whose defaults (the values this arm was
# sized for, e.g. torque limits of 1.25 and 0.3 N m) are stated there and nowhere else.
env: {}
