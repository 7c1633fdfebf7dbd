# Wrist (4th axis) servo angle, as in the maker's ROS 1 swiftpro/angle4th.
float64 angle4th   # degrees, 0..180, 90 = centred
