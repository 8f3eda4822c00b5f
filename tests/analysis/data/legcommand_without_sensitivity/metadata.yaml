rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 56490903
  starting_time:
    nanoseconds_since_epoch: 1797536315682974886
  message_count: 58
  topics_with_message_count:
    - topic_metadata:
        name: /pronk/stiffness
        type: pronk_msgs/msg/StiffnessEstimate
        serialization_format: cdr
        offered_qos_profiles:
          - history: unknown
            depth: 0
            reliability: reliable
            durability: transient_local
            deadline:
              sec: 9223372036
              nsec: 854775807
            lifespan:
              sec: 9223372036
              nsec: 854775807
            liveliness: automatic
            liveliness_lease_duration:
              sec: 9223372036
              nsec: 854775807
            avoid_ros_namespace_conventions: false
        type_description_hash: RIHS01_c33e51f03a21ed68c0f68ae3086df3f0e6b31f70fa615845ab459cd190adc4f9
      message_count: 8
    - topic_metadata:
        name: /pronk/gait_event
        type: pronk_msgs/msg/GaitEvent
        serialization_format: cdr
        offered_qos_profiles:
          - history: unknown
            depth: 0
            reliability: reliable
            durability: volatile
            deadline:
              sec: 9223372036
              nsec: 854775807
            lifespan:
              sec: 9223372036
              nsec: 854775807
            liveliness: automatic
            liveliness_lease_duration:
              sec: 9223372036
              nsec: 854775807
            avoid_ros_namespace_conventions: false
        type_description_hash: RIHS01_470332055b70b07a3a599103449bef7c0947bf4cae245c1c87f91cb875fb9de0
      message_count: 32
    - topic_metadata:
        name: /pronk/leg_command
        type: pronk_msgs/msg/LegCommand
        serialization_format: cdr
        offered_qos_profiles:
          - history: unknown
            depth: 0
            reliability: reliable
            durability: transient_local
            deadline:
              sec: 9223372036
              nsec: 854775807
            lifespan:
              sec: 9223372036
              nsec: 854775807
            liveliness: automatic
            liveliness_lease_duration:
              sec: 9223372036
              nsec: 854775807
            avoid_ros_namespace_conventions: false
        type_description_hash: RIHS01_df91b75757c180ceb76234887cb596e91c07ab3828f7da65d322fa06d724ad00
      message_count: 9
    - topic_metadata:
        name: /pronk/apex
        type: pronk_msgs/msg/ApexState
        serialization_format: cdr
        offered_qos_profiles:
          - history: unknown
            depth: 0
            reliability: reliable
            durability: volatile
            deadline:
              sec: 9223372036
              nsec: 854775807
            lifespan:
              sec: 9223372036
              nsec: 854775807
            liveliness: automatic
            liveliness_lease_duration:
              sec: 9223372036
              nsec: 854775807
            avoid_ros_namespace_conventions: false
        type_description_hash: RIHS01_9cc5505030f7ba7a3e278e3f310a09a9ae6b12b1cb8dc3a2be8a22e612d67231
      message_count: 9
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
    - legcommand_without_sensitivity_0.mcap
  files:
    - path: legcommand_without_sensitivity_0.mcap
      starting_time:
        nanoseconds_since_epoch: 1797536315682974886
      duration:
        nanoseconds: 56490903
      message_count: 58
  custom_data:
    recorder: pronk_recorder
    pronk.scenario: stiffness_low_20
  ros_distro: jazzy
