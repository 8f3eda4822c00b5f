# Continuous body state of the simulated robot, sampled at a fixed simulated rate.

uint8 FLIGHT=0
uint8 COMPRESSION=1
uint8 DECOMPRESSION=2

std_msgs/Header header   # stamp: simulated time of the sample
uint32 stride            # index n of the apex that started the current stride
float64 y                # horizontal COM position [m]
float64 z                # COM height above the ground [m]
float64 pitch            # body pitch alpha, nose up positive [rad]
float64 y_dot            # forward COM velocity [m/s]
float64 z_dot            # vertical COM velocity, up + [m/s]
float64 pitch_rate       # body pitch rate [rad/s]
uint8 phase              # FLIGHT, COMPRESSION or DECOMPRESSION (of the virtual leg)
float64[] leg_length     # per leg (front, middle, rear; one entry for SLIP) length [m]
float64[] hip_torque     # per leg hip motor torque, counter-clockwise + [N m]
bool[] leg_in_contact    # per leg: toe on the ground
