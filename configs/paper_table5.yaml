# Paper Table 5: the validation case the paper takes from an earlier study ("Chiaming").
# Sources: "paper" = Table 5 or the text of "Dynamic analysis of two-link flexible manipulator
# using FEM undergoing bending-torsional vibrations" (docs/paper_reproduction.md compares);
# "derived" = computed from paper values; "assumption" = our choice, the paper gives nothing.
# Floats are written as 1.0e+N so that any YAML 1.1 reader (plain PyYAML) parses them as floats.
name: paper_table5
description: >-
  Paper Table 5 validation case: L1 = L2 = 1 m, m1 = m2 = 5 kg (rho A = 5 kg/m), E = 2e11 Pa,
  I = 5e-9 m^4 (EI = 1000 N m^2), theta = (0, 5 deg) at rest, tau1 a 2 N m half sine lasting
  1 s, tau2 = 0, horizontal plane (no gravity in the plane), undamped. Lowest frequencies
  reported near 2 and 12 Hz.
links:
  - length: 1.0          # paper (Table 5: L1 = L2 = 1 m)
    E: 2.0e+11           # paper (Table 5)
    G: 7.7e+10           # assumption: steel (E / (2 (1 + 0.3))); unused by the plane element
    rho: 7850.0          # assumption: steel; with A below rho A = 5 kg/m (paper: m = 5 kg, L = 1 m)
    section:
      A: 6.369426751592357e-04   # derived: 5 / 7850, so rho A = 5 kg/m
      Iz: 5.0e-09        # paper (Table 5: I = 5e-9 m^4), in-plane bending
      # Iy, J, Ip are unused by the plane element; they are those of the solid rectangle with
      # this A and Iz (b = 9.706 mm in plane, h = 65.63 mm out of plane). Derived, 5 digits.
      Iy: 2.2860e-07     # derived: b h^3 / 12
      J: 1.8136e-08      # derived: Saint-Venant series for the b x h rectangle
      Ip: 2.3360e-07     # derived: Iy + Iz
  - length: 1.0          # paper (Table 5)
    E: 2.0e+11           # paper (Table 5)
    G: 7.7e+10           # assumption: steel; unused
    rho: 7850.0          # assumption (as link 1)
    section:
      A: 6.369426751592357e-04   # derived: 5 / 7850
      Iz: 5.0e-09        # paper (Table 5)
      Iy: 2.2860e-07     # derived, unused (as link 1)
      J: 1.8136e-08      # derived, unused (as link 1)
      Ip: 2.3360e-07     # derived, unused (as link 1)
hubs:                    # paper gives none: no hub inertia
  - {mass: 0.0, inertia: 0.0}
  - {mass: 0.0, inertia: 0.0}
payload: {mass: 0.0, inertia: 0.0}   # paper gives none
# The validation arm moves in a horizontal plane, so no gravity acts in the plane of motion.
# Gravity out of plane (0, 0, -9.81) would do no work on the planar (plane-element) model and
# change nothing; (0, 0, 0) says so directly. Assumption.
gravity: [0.0, 0.0, 0.0]
damping: {kelvin_voigt: 0.0}         # assumption: the paper states no damping for this case
discretization:
  element: plane         # paper: planar validation case (bending only)
  elements_per_link: 4   # assumption: the paper used 1 ("one finite element per link"); 4 gives
                         # converged lowest frequencies
  axial: false           # assumption: project default
  modes: null            # full FE model
torques:
  - {kind: half_sine, amplitude: 2.0, duration: 1.0}   # paper (Table 5: 2 N m half sine, 1 s)
  - {kind: zero}                                        # paper (Table 5: 0 N m)
initial:
  theta: [0.0, 0.08726646259971647]  # paper (Table 5: theta1 = 0, theta2 = 5 deg = 5 pi / 180 rad)
  dtheta: [0.0, 0.0]                 # paper (Table 5: at rest)
