# Paper Table 3: two-link flexible manipulator, coupled bending-torsion, as the paper states it.
# Sources: "paper" = Table 3 or the text of "Dynamic analysis of two-link flexible manipulator
# using FEM undergoing bending-torsional vibrations" (docs/paper_reproduction.md compares);
# "derived" = computed from paper values; "assumption" = our choice, the paper gives nothing.
# The paper's values are physically inconsistent: both bending planes get the
# thin-direction EI of the strips, and rho and G are steel's while EI implies aluminium's E.
# paper_table3_consistent.yaml is the physically consistent variant.
# Floats are written as 1.0e+N so that any YAML 1.1 reader (plain PyYAML) parses them as floats.
name: paper_table3
description: >-
  Paper Table 3, bending-torsion (space-frame element, undamped): L1 = L2 = 0.5 m,
  EIy = EIz = 14.93 N m^2 (link 1) and 1.017 N m^2 (link 2), sections 4 cm x 4 mm and
  5.17 cm x 1.5 mm, rho = 7850 kg/m^3, G = 8.08e10 N/m^2, square-wave torques 0.05 and
  0.01 N m with period 0.1 s, gravity in the plane of motion. E = 70 GPa is implied by the
  EI values; J and Ip are those of the stated rectangles.
links:
  - length: 0.5          # paper (Table 3: L1 = L2 = 0.5 m)
    E: 7.0e+10           # derived: the E (aluminium) for which 14.93 = E x 0.04 x 0.004^3 / 12
    G: 8.08e+10          # paper (Table 3: modulus of rigidity of both links; steel's value)
    rho: 7850.0          # paper (Table 3; steel's value)
    section:
      A: 1.6e-04         # derived: 4 cm x 4 mm (paper, Table 3 cross-section of link 1)
      Iy: 2.1328571428571427e-10   # derived: EIy / E = 14.93 / 7.0e10 (paper: EIy = EIz)
      Iz: 2.1328571428571427e-10   # derived: EIz / E = 14.93 / 7.0e10
      # Assumption (the paper gives neither): J and Ip of the real 4 cm x 4 mm rectangle.
      J: 7.9955e-10      # derived: Saint-Venant series, 0.04 x 0.004 rectangle
      Ip: 2.1547e-08     # derived: Iy + Iz of the real rectangle,
                         # (0.04 x 0.004^3 + 0.004 x 0.04^3) / 12
  - length: 0.5          # paper (Table 3)
    E: 7.0e+10           # derived: as link 1 (1.017 = E x 0.0517 x 0.0015^3 / 12 within 0.08 %)
    G: 8.08e+10          # paper (Table 3)
    rho: 7850.0          # paper (Table 3)
    section:
      A: 7.755e-05       # derived: 5.17 cm x 1.5 mm (paper, Table 3 cross-section of link 2)
      Iy: 1.4528571428571427e-11   # derived: EIy / E = 1.017 / 7.0e10 (paper: EIy = EIz)
      Iz: 1.4528571428571427e-11   # derived: EIz / E = 1.017 / 7.0e10
      # Assumption (the paper gives neither): J and Ip of the real 5.17 cm x 1.5 mm rectangle.
      J: 5.7099e-11      # derived: Saint-Venant series, 0.0517 x 0.0015 rectangle
      Ip: 1.7288e-08     # derived: Iy + Iz of the real rectangle
hubs:                    # assumption: the paper gives no hub inertia
  - {mass: 0.0, inertia: 0.0}
  - {mass: 0.0, inertia: 0.0}
payload: {mass: 0.0, inertia: 0.0}   # assumption: the paper gives no payload
gravity: [0.0, -9.81, 0.0]           # paper: g = {0, g, 0} (vertical arm); we take it along -Y
damping: {kelvin_voigt: 0.0}         # paper: "Damping is not considered" (Sec. 4.3)
discretization:
  element: space         # paper (Table 3: space-frame element)
  elements_per_link: 5   # paper: Table 4's "10 FEs" case, i.e. 5 a link
  axial: false           # assumption: project default (near-inextensible links)
  modes: null            # full FE model
torques:
  - {kind: square, amplitude: 0.05, period: 0.1}   # paper (Table 3: joint-1 square wave)
  - {kind: square, amplitude: 0.01, period: 0.1}   # paper (Table 3: joint-2 square wave)
initial: {theta: [0.0, 0.0], dtheta: [0.0, 0.0]}   # assumption: the paper states none (at rest)
