# The FlexArm2BT-v0 arm with a 19-coordinate reduced basis: a higher-fidelity plant to
# evaluate controllers on.
#
# Everything but discretization.modes and the env section's integrator is
# configs/flexarm2bt_v0.yaml's (keep the two in step). Its basis has stiff modes (the fastest
# 4.26 kHz) that an explicit step must resolve (RK8: 103 substeps a 10 ms period), so it is
# stepped by the linearly implicit ROS34PW2 (flexarm_env.dynamics.integrate.ROS34PW2), which
# need not, at 32 steps a period. Measured (2026-12-22, through the env, from the full-model
# reference's starts mapped onto this basis, under its recorded LQR torques;
# tests/test_env_full_model.py):
# - against the full FE model (8 elements a link, Radau at rtol 1e-9), `suppress` 3 s: joint
#   angles within 5.3e-4 rad, every tip quantity within 1.92 % of its peak (the default arm's
#   8 coordinates: 0.19 rad, up to 114 %; RK8 at 103 substeps on this basis: 1.05e-3 rad,
#   1.74 %); `reach` 3 s: joints 4.0e-4 rad, every quantity within 0.13 % but link 2's twist
#   (17 % of a 8.9e-5 rad peak, the basis's: DOP853 on it gives the same).
# - cost: benchmarks/fine_plant.py (single-env step times of this plant on both integrators
#   and of the default arm, in one run).
# Use: gym.make("FlexArm2BT-v0", config="configs/flexarm2bt_v0_fine.yaml"), or
# python -m agents.evaluate --plant-config configs/flexarm2bt_v0_fine.yaml ... (SB3 agents
# trained on the default arm act on this one; the model-based baselines are designed on it).
name: flexarm2bt_v0_fine
description: >-
  FlexArm2BT-v0 arm with a 19-coordinate basis: paper Table 3 geometry in aluminium with section-derived
  properties, a 0.25 kg elbow motor and a 50 g payload, horizontal plane of motion with gravity
  out of plane, 1-4 % Rayleigh damping, 19 modes (space frame, modal reduction).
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
  # 19 elastic coordinates in the coupled basis (docs/model_reduction.md, "Tracking the full
  # FE model under recorded torques")
  modes:
    - {inplane: 3, outplane: 3, torsion: 3, axial: 0}   # link 1
    - {inplane: 4, outplane: 3, torsion: 3, axial: 0}   # link 2
  basis: coupled

# Environment settings (task, control period, torque limits, reward weights, termination, ...):
# any field of flexarm_env.envs.settings.EnvSettings, whose defaults (the values this arm was
# sized for, e.g. torque limits of 1.25 and 0.3 N m) are stated there and nowhere else.
# ROS34PW2 at 32 steps a 10 ms period (above); RK8 would need 103.
env: {integrator: ros34pw2, substeps: 32}
