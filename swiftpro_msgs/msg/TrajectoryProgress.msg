# How the trajectory being followed stands (swiftpro_driver/trajectory_progress), at each report of
# the arm, and once more when it ends. REP 103 units: metres and seconds.
std_msgs/Header header
string state                # running, succeeded, replaced, stopped, aborted (a refused one: aborted at once)
string message              # why it ended, in words
float64 elapsed             # seconds since the trajectory's time 0
float64 duration            # seconds, the last point's time_from_start
geometry_msgs/Point desired # where the tool should be now, metres
geometry_msgs/Point actual  # where it is by the driver's model of the reported angles, metres
float64 tracking_error      # distance between the two, metres
float64 path_deviation      # distance from the tool to the path, whenever it passes there, metres
float64 lateness            # how late the tool is along the path, seconds (negative: early)
uint32 unconfirmed_moves    # streamed moves whose acknowledgement never came (lost on the line, or their reply was): each ran, or the arm went straight past it; 3.x: as the next reply comes, 4.x: at the end
