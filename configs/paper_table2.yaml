# Paper Table 2: two-link flexible manipulator, bending vibrations only.
# Sources: "paper" = Table 2 or the text of "Dynamic analysis of two-link flexible manipulator
# using FEM undergoing bending-torsional vibrations" (docs/paper_reproduction.md compares);
# "derived" = computed from paper values; "assumption" = our choice, the paper gives nothing.
# Floats are written as 1.0e+N so that any YAML 1.1 reader (plain PyYAML) parses them as floats.
name: paper_table2
description: >-
  Paper Table 2, bending only (plane-frame element, Kelvin-Voigt damping): L1 = L2 = 1 m,
  EI = 5.68e5 N m^2, A = 0.0419 m^2, rho = 7850 kg/m^3, step torques 0.1 and 0.01 N m, gravity
  in the plane of motion. The paper gives EI only (we take steel's E) and no damping
  coefficient (we take 1 % of critical in the first locked-joint mode).
links:
  - length: 1.0          # paper (Table 2: L1 = L2 = 1 m)
    E: 2.0e+11           # assumption: steel, consistent with rho = 7850; the paper gives only EI
    G: 7.7e+10           # assumption: steel (E / (2 (1 + 0.3))); unused by the plane element
    rho: 7850.0          # paper (Table 2)
    section:
      A: 0.0419          # paper (Table 2)
      Iz: 2.84e-06       # derived: EI / E = 5.68e5 / 2.0e11 (in-plane bending; EI from Table 2)
      # Iy, J, Ip are unused by the plane element; they are those of the solid rectangle with the
      # paper's A and Iz (b = 28.52 mm in plane, h = 1.4692 m out of plane), so that switching
      # to the space element gives a self-consistent (if odd) section. Derived, 5 digits.
      Iy: 7.5366e-03     # derived: b h^3 / 12
      J: 1.1221e-05      # derived: Saint-Venant series for the b x h rectangle
      Ip: 7.5394e-03     # derived: Iy + Iz
  - length: 1.0          # paper (Table 2)
    E: 2.0e+11           # assumption: steel (as link 1)
    G: 7.7e+10           # assumption: steel; unused by the plane element
    rho: 7850.0          # paper (Table 2)
    section:
      A: 0.0419          # paper (Table 2)
      Iz: 2.84e-06       # derived: EI / E (as link 1)
      Iy: 7.5366e-03     # derived, unused (as link 1)
      J: 1.1221e-05      # derived, unused (as link 1)
      Ip: 7.5394e-03     # derived, unused (as link 1)
hubs:                    # assumption: the paper gives no hub inertia
  - {mass: 0.0, inertia: 0.0}
  - {mass: 0.0, inertia: 0.0}
payload: {mass: 0.0, inertia: 0.0}   # assumption: the paper gives no payload
gravity: [0.0, -9.81, 0.0]           # paper: g = {0, g, 0} in the ground frame (vertical arm);
                                     # we take it acting along -Y
damping:
  # The paper names Kelvin-Voigt damping (Table 2 "Mode of damping"; text "Viscoelastic damping
  # [22] ... Kelvin-Voigt elements") but gives no coefficient. Assumption: eta such that the
  # first locked-joint mode (straight arm = 2 m clamped-free beam, omega_1 = 1.8751^2
  # sqrt(EI / (rho A)) / (2 m)^2 = 36.53 rad/s, 5.81 Hz) has zeta_1 = eta omega_1 / 2 = 1.0 %.
  # Kelvin-Voigt damping grows with frequency: the first mode of a single 1 m link (146 rad/s)
  # then gets 4 %.
  kelvin_voigt: 5.5e-04  # [s] assumption (see above)
discretization:
  element: plane         # paper (Table 2: plane-frame element)
  elements_per_link: 1   # paper: "one finite element per link ... nine degrees of freedom";
                         # use with_discretization(elements_per_link=...) for converged results
  axial: false           # assumption: project default (near-inextensible links)
  modes: null            # full FE model
torques:
  - {kind: step, amplitude: 0.1}    # paper (Table 2: joint-1 torque 0.1 N m, step)
  - {kind: step, amplitude: 0.01}   # paper (Table 2: joint-2 torque 0.01 N m, step)
initial: {theta: [0.0, 0.0], dtheta: [0.0, 0.0]}   # assumption: the paper states none (at rest)
