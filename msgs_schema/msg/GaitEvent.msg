# A discrete gait event of the simulated robot.

uint8 TOUCHDOWN=0
uint8 BOTTOM=1
uint8 LIFTOFF=2
uint8 APEX=3
uint8 FALL=4

std_msgs/Header header  # stamp: simulated time of the event
uint8 kind              # one of the constants above
uint32 stride           # index n of the apex that started the stride holding the event
int8 leg                # leg index (0 front, 1 middle, 2 rear); -1 the virtual (template) leg
string detail           # for FALL: the failure kind (e.g. "fell_over"); empty otherwise
