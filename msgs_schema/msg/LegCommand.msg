# Gait-level command u_n answering apex n, with the dead-beat solve's prediction of apex n+1 and
# its diagnostics. input_set says which inputs the solve chose: "traction" (SLIP-T, the Slimpod
# default: touchdown angle and a hip torque that follows the leg's radial force,
# tau(t) = hip_torque F_r(t) / (m g), touchdown_length = liftoff_length = l0), "torque" (SLIP-T
# with the constant stance hip torque hip_torque, lengths l0) or "radial" (the seed's touchdown
# angle and lengths, hip_torque = 0).

std_msgs/Header header      # stamp: simulated time of the apex this command answers
uint32 stride               # index n of the ApexState this command answers
uint32 run_id               # run identity of the ApexState this command answers
float64 touchdown_angle     # theta_td: virtual leg angle from vertical at touchdown, toe ahead [rad]
float64 touchdown_length    # r_td: virtual leg length at touchdown, rest length until bottom [m]
float64 liftoff_length      # r_lo: virtual leg length at lift-off, rest length after bottom [m]
float64 hip_torque          # SLIP-T hip torque: constant ("torque") or at F_r = m g ("traction"), forward + [N m]
string input_set            # "traction", "torque" or "radial": the inputs the solve chose (see above)
float64 predicted_height    # height of apex n+1 the approximate map predicts for this command [m]
float64 predicted_speed     # forward speed of apex n+1 the map predicts [m/s]
float64 map_stiffness       # template stiffness k_hat the map used for this solve [N/m]
bool feasible               # true: dead-beat (the map reaches the target within the bounds)
float64 residual            # relative residual |f_hat(X_n, u_n) - X*| / |X*| of the solve [-]
float64 solve_time          # wall-clock time the solve took [s]
# Sensitivity S = d X_hat_{n+1} / d p of the prediction to each adapted map parameter p at
# (X_n, u_n, p_n), one entry per parameter: the stiffness k_hat (per N/m), then the output bias
# beta_hat (per unit fraction of X*, i.e. X* itself; recordings older than it carry the first
# only). The adapter needs no map of its own with it. Empty: the map predicts no completed stride.
float64[] sensitivity_height  # d z_hat_{n+1} / d p [m per unit of p]
float64[] sensitivity_speed   # d ydot_hat_{n+1} / d p [(m/s) per unit of p]
# The map's output bias beta_hat, a fraction of X* added to every prediction: the scenario's,
# adapted by the two-parameter law "mit2" only (ours, not the paper's). Older recordings read 0.
float64 map_output_bias     # output bias beta_hat the map used for this solve [-, fraction of X*]
