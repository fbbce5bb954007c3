# Linear MPC of the FlexArm environments (agents/mpc.py), keyed by env id like configs/lqr.yaml.
#
# horizon: prediction horizon [control periods]; the terminal cost is the LQR cost-to-go.
# linearization_step: spacing [rad] of the grid of operating points the plant is linearised
#   at as the arm moves; within target_radius [rad] of the target the target's own
#   linearisation (LQR's) is used.
# weights / suppress_weights: stage weights in the format of configs/lqr.yaml's (Bryson's
#   rule); null takes the LQR weights of configs/lqr.yaml for the task.
# solver: OSQP's ADMM tolerances (on the cost scaled to unit mean Hessian diagonal), iterations
#   before a solve falls back to the saturated LQR action, the initial step size and its
#   adaptation (reset after every solve), and polishing (the exact minimiser from the active
#   set: with it MPC near the target equals LQR to 4e-13 of the torque limit).
FlexArm2BT-v0: &flexarm
  horizon: 20            # 0.2 s; reach: 20 and 30 both settled 16/16 tuning episodes, 15 15/16
  linearization_step: 0.1
  target_radius: 0.05
  weights: null          # reach: the LQR weights
  # suppress: Bryson bounds on the vibration the evaluation measures (tip deflections and the
  # in-plane rate), loose joint bounds for detectability, torque 10x cheaper than LQR's; on
  # the tuning episodes (seeds 100-115) 0.0855 mm RMS against the optimum's 0.0822 (LQR's
  # weights in MPC: 0.104)
  suppress_weights:
    tip: null
    joint_angle: 1.0
    joint_rate: 10.0
    inplane: 1.0e-4
    outplane: 1.0e-4
    twist: null
    inplane_rate: 0.05
    outplane_rate: null
    twist_rate: null
    torque: 10.0
  # state constraints, softened by one slack (exact penalty): the predicted link rates and
  # in-plane tip deflections within this fraction of the env's validity limits
  constraint_margin: 0.7
  constraint_penalty: 1.0e+4
  # mpc-output without them: on the Kalman estimate they lowered reach success on the tuning
  # episodes (seeds 2000-2049) from 0.80 to 0.72 and terminations rose from 0.02 to 0.06
  # (full-state MPC: 0.98 with and without, on the same episodes)
  output_constraints: false
  solver:
    eps_abs: 1.0e-4
    eps_rel: 1.0e-4
    max_iter: 4000
    rho: 0.1
    adaptive_rho: true
    polish: true
FlexArm2B-v0: *flexarm
