# Template stiffness estimate from the adapter (MIT-rule update on the map's prediction error).

std_msgs/Header header      # stamp: simulated time of the apex whose error drove the update
uint32 stride               # index n+1 of that apex; the estimate is for the solve answering it
uint32 run_id               # run identity of the ApexState whose error drove the update
float64 stiffness           # estimated template stiffness k_hat_{n+1} [N/m]
float64 previous_stiffness  # estimate k_hat_n the prediction was made with [N/m]
float64 error_height        # e_z = z_{n+1} - z_hat_{n+1}, measured minus predicted height [m]
float64 error_speed         # e_ydot = ydot_{n+1} - ydot_hat_{n+1} [m/s]
float64 gain                # adaptive gain gamma of the update [-]
bool accepted               # false: the error was rejected and the estimate left unchanged
string reason               # why the error was rejected (empty when accepted)
# Ours, beyond the paper: the two-parameter law "mit2" (docs/two_parameter_adaptation.md) also
# adapts the map's output bias beta_hat, a fraction of the target apex added to every prediction.
# Under the paper's laws both equal the scenario's bias. Recordings older than them read 0.
float64 output_bias           # estimated output bias beta_hat_{n+1} [-, fraction of X*]
float64 previous_output_bias  # beta_hat_n the prediction was made with [-]
