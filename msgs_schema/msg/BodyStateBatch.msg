# The BodyState samples of one stride in one message: what a lockstep (full-speed) run publishes
# on /pronk/body_state_batch instead of one BodyState per sample (a realtime run publishes those).
# Sample i is stamps[i], y[i], ..., phase[i]; the per-leg arrays are sample-major with `legs`
# values per sample: leg_length[i * legs + j] is leg j (front, middle, rear) at sample i.

std_msgs/Header header             # stamp: simulated time of the first sample; frame_id: world
uint32 stride                      # index n of the apex that started the stride
uint32 legs                        # per-leg values per sample (3 for the Slimpod, 1 for SLIP)
builtin_interfaces/Time[] stamps   # simulated time of each sample
float64[] y                        # horizontal COM position [m]
float64[] z                        # COM height above the ground [m]
float64[] pitch                    # body pitch alpha, nose up positive [rad]
float64[] y_dot                    # forward COM velocity [m/s]
float64[] z_dot                    # vertical COM velocity, up + [m/s]
float64[] pitch_rate               # body pitch rate [rad/s]
uint8[] phase                      # BodyState.FLIGHT, COMPRESSION or DECOMPRESSION
float64[] leg_length               # per leg and sample: length [m]
float64[] hip_torque               # per leg and sample: hip motor torque, counter-clockwise + [N m]
bool[] leg_in_contact              # per leg and sample: toe on the ground
