# Nominal geometry of the uArm Swift Pro's vector-loop model (normal mode).
# Values in the units of the names (mm, deg). With these values the model's tool point equals the
# firmware's FK exactly. See docs/kinematics.md for where each parameter is on the mechanism.
geometry:
  shoulder_forward_mm: 13.2
  shoulder_height_mm: 106.6
  lower_arm_mm: 142.07
  upper_arm_mm: 158.81
  left_offset_deg: 0.0
  right_offset_deg: 0.0
  crank_mm: 35.0
  connecting_rod_mm: 142.07
  lever_mm: 35.0
  lever_bend_deg: 10.0
  right_axis_forward_mm: 0.0
  right_axis_up_mm: 0.0
  ground_link_forward_mm: -37.0
  ground_link_up_mm: 15.0
  rear_rod_mm: 142.07
  plate_rear_mm: 39.92492955535426
  plate_angle_deg: -127.93210043758978
  plate_front_mm: 40.0
  front_rod_mm: 158.81
  effector_forward_mm: 34.64101615137755
  effector_up_mm: 19.999999999999996
  tool_forward_mm: 56.65
  tool_down_mm: 74.55
  base_offset_deg: 0.0
mode: 0
