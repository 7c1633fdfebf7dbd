# Tool points with times for the driver to follow (swiftpro_driver/cartesian_path), straight between
# them. REP 103 units: metres and seconds.
std_msgs/Header header                          # stamp unused; frame_id informative (the arm's base frame)
geometry_msgs/Point[] points                    # tool points, metres, in the frame of /joint_states' model
builtin_interfaces/Duration[] time_from_start   # one per point, increasing; a first point after 0 is reached from where the tool is
