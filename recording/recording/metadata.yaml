rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 0
  files:
  - duration:
      nanoseconds: 0
    message_count: 0
    path: recording.mcap
    starting_time:
      nanoseconds_since_epoch: 9223372036854775807
  message_count: 0
  relative_file_paths:
  - recording.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 9223372036854775807
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 0
    topic_metadata:
      name: /SwiftproState_topic
      offered_qos_profiles: []
      serialization_format: cdr
      type: swiftpro_msgs/msg/SwiftproState
      type_description_hash: 
        RIHS01_a8fa8f7e3ed9f4d24ce1310f665cba6faed7641e87244fbbd26250e589fb95df
  - message_count: 0
    topic_metadata:
      name: /tracker/point
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PointStamped
      type_description_hash: 
        RIHS01_4c0296af86e01e562e9e0405d138a01537247580076c58ea38d7923ac1045897
  version: 9
