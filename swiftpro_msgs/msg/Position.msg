# Cartesian target of the tool point, as in the maker's ROS 1 swiftpro/position.
float64 x   # millimetres, firmware frame
float64 y   # millimetres, firmware frame
float64 z   # millimetres, firmware frame
