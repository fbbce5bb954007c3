# Model-based baselines of the FlexArm environments (agents/lqr.py, agents/baselines.py),
# keyed by env id like rl-baselines3-zoo's hyperparameter files; read and validated by
# agents/controller_config.py (ControllerConfig).
#
# weights: LQR weights by Bryson's rule. Each entry is the largest acceptable value of a
#   physical quantity (deviation from the target's rest state); it adds C^T C / value^2 to Q.
#   null leaves the quantity out. torque is the acceptable torque as a fraction of each joint's
#   limit: R = diag(1 / (torque * tau_max)^2). `weights` serve the reach task;
#   `suppress_weights` the suppress task, where holding the joints stiffly against the released
#   deflection would lock the arm into its (lower, less damped) clamped modes: looser joint and
#   tip bounds, a tighter in-plane deflection bound, a loose twist bound (the torsion mode is
#   nearly uncontrollable from the joint torques, and chasing it costs in-plane vibration).
#   The values come from a random search on episodes other than the tests' (seeds 100-115
#   for suppress, 0-7 and three small moves for reach).
# kalman: noise model of the steady-state Kalman filter of lqr-output (reach; suppress_kalman
#   for suppress). The env's observations are noise-free, so these are design choices that set
#   the filter bandwidth: trusting the observations more (observation 1e-4) keeps the estimate
#   on large reach moves, trusting the model more (3e-3) suppresses vibration better. Chosen
#   from 1e-5 to 1e-2 on episodes other than the evaluated ones (seeds 2000-2049).
# pd: joint PD baseline, each joint tuned as a rigid inertia to this natural frequency [Hz] and
#   damping ratio. Sampled at the 10 ms control period, the rate gain is bounded by the light
#   elbow hub, not by the link inertia it is tuned to: at 0.2 Hz, damping ratios above about
#   0.6 make the linearised sampled loop unstable (|z| = 1.11 at 1.5, an 18-19 Hz elbow
#   oscillation), and faster settings need more rate gain still. 0.2 Hz with damping 0.5 is
#   stable at every target checked and scored best of 0.2-0.5 Hz x 0.3-0.5 on seeds 2000-2049.
FlexArm2BT-v0: &flexarm
  weights:
    tip: 0.01              # [m] tip B position error, each world axis
    joint_angle: 0.1       # [rad] joint angle error
    joint_rate: 1.0        # [rad/s]
    inplane: 5.0e-4        # [m] in-plane tip deflection of each link (about the static shape)
    outplane: 1.0e-3       # [m] out-of-plane tip deflection of each link
    twist: 0.02            # [rad] tip twist of each link
    inplane_rate: 0.1      # [m/s]
    outplane_rate: 0.01    # [m/s]
    twist_rate: 0.1        # [rad/s]
    torque: 1.0            # fraction of the torque limit
  suppress_weights:
    tip: 0.15
    joint_angle: 0.4
    joint_rate: 7.0
    inplane: 6.3e-5
    outplane: 2.6e-3
    twist: 5.4e-3
    inplane_rate: 0.016
    outplane_rate: 0.018
    twist_rate: 0.7
    torque: 1.0
  kalman:
    torque: 0.05           # std of an unmodelled torque disturbance, fraction of the limit
    state: 1.0e-5          # std of a white disturbance on every state per period
    observation: 1.0e-4    # std of each (order-one, scaled) observation entry
  suppress_kalman:
    torque: 0.05
    state: 1.0e-5
    observation: 3.0e-3
  pd:
    frequency: 0.2         # [Hz]
    damping_ratio: 0.5
FlexArm2B-v0: *flexarm
