# The GaitEvents of one stride in one message: what a lockstep (full-speed) run publishes on
# /pronk/gait_event_batch instead of one GaitEvent per event (a realtime run publishes those).

std_msgs/Header header  # stamp: simulated time of the stride's first event; frame_id: world
uint32 stride           # index n of the apex that started the stride
GaitEvent[] events      # the stride's events in time order, each as a realtime run publishes it
