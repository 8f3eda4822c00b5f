# Apex state of the pronking robot: the Poincare section where the COM vertical velocity is zero.
# Published by the simulator once per stride; the dead-beat controller answers it.

std_msgs/Header header  # stamp: simulated time of the apex; frame_id: the world (ground) frame
uint32 stride           # stride index n of this apex (0 = the initial apex)
uint32 run_id           # run identity: the simulator's, drawn at its start (0: none, an older recording)
float64 height          # COM height z above the ground [m]
float64 speed           # forward COM velocity y_dot [m/s]
float64 pitch           # body pitch alpha, nose up positive [rad] (0 for the SLIP template)
float64 pitch_rate      # body pitch rate alpha_dot [rad/s]
float64 position        # horizontal COM position y [m]
