# State of the arm, field for field the maker's ROS 1 swiftpro/SwiftproState.
# Units follow the maker's message (not REP 103): degrees and millimetres.
float64 motor_angle1    # base motor angle B, degrees (firmware convention, 90 = straight ahead)
float64 motor_angle2    # left motor angle L (lower arm, up from horizontal), degrees
float64 motor_angle3    # right motor angle R (upper arm, down from horizontal), degrees
float64 motor_angle4    # wrist servo angle, degrees (90 = centred)
float64 x               # tool point x in the firmware frame, millimetres
float64 y               # tool point y in the firmware frame, millimetres
float64 z               # tool point z in the firmware frame, millimetres
uint8 pump              # suction pump: 0 off, 1 on
uint8 swiftpro_status   # motors: 0 detached, 1 attached
uint8 gripper           # gripper: 0 open, 1 closed
