# Physically consistent variant of paper Table 3 (bending-torsion). Same geometry, torques,
# gravity and discretization as paper_table3.yaml, but one material (aluminium) and all section
# properties from the stated rectangles, with the thin side in the plane of motion: Iz (in-plane
# bending) is the flexible direction, Iy (out of plane) is 100 (link 1) to 1188 (link 2) times
# stiffer, and J is the Saint-Venant constant. In-plane EIz = 14.93 and 1.018 N m^2 then agree
# with the paper's values.
# Sources: "paper" = Table 3 / text; "derived" = computed; "assumption" = our choice.
name: paper_table3_consistent
description: >-
  Paper Table 3 made physically consistent: aluminium (E = 70 GPa, G = 26 GPa,
  rho = 2700 kg/m^3), rectangular sections 4 mm x 40 mm and 1.5 mm x 51.7 mm with the thin
  side in plane (so EIz matches the paper's 14.93 and 1.017 N m^2), section properties computed
  from the rectangles; square-wave torques 0.05 and 0.01 N m with period 0.1 s, gravity in the
  plane of motion, undamped.
links:
  - length: 0.5          # paper (Table 3)
    E: 7.0e+10           # assumption: aluminium (the E implied by the paper's EI)
    G: 2.6e+10           # assumption: aluminium
    rho: 2700.0          # assumption: aluminium
    section: {b: 0.004, h: 0.04}      # paper: 4 cm x 4 mm; b (in plane) = the thin side
  - length: 0.5          # paper (Table 3)
    E: 7.0e+10           # assumption: aluminium
    G: 2.6e+10           # assumption: aluminium
    rho: 2700.0          # assumption: aluminium
    section: {b: 0.0015, h: 0.0517}   # paper: 5.17 cm x 1.5 mm; b (in plane) = the thin side
hubs:                    # assumption: the paper gives no hub inertia
  - {mass: 0.0, inertia: 0.0}
  - {mass: 0.0, inertia: 0.0}
payload: {mass: 0.0, inertia: 0.0}   # assumption: the paper gives no payload
gravity: [0.0, -9.81, 0.0]           # paper: g = {0, g, 0} (vertical arm); we take it along -Y
damping: {kelvin_voigt: 0.0}         # paper: undamped (Sec. 4.3)
discretization:
  element: space         # paper (Table 3)
  elements_per_link: 5   # paper: "10 FEs"
  axial: false           # assumption: project default
  modes: null            # full FE model
torques:
  - {kind: square, amplitude: 0.05, period: 0.1}   # paper (Table 3)
  - {kind: square, amplitude: 0.01, period: 0.1}   # paper (Table 3)
initial: {theta: [0.0, 0.0], dtheta: [0.0, 0.0]}   # assumption: at rest
