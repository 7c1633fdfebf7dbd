# A tolerance for one component of a joint with several degrees of freedom (planar, floating),
# whose error is no single number: along one axis, the whole translation (Euclidean, m, m/s,
# m/s^2), or the rotation (the angle between the quaternions, rad, rad/s, rad/s^2). Z_AXIS only
# for a floating joint.
uint16 X_AXIS=1
uint16 Y_AXIS=2
uint16 Z_AXIS=3
uint16 TRANSLATION=4
uint16 ROTATION=5

string joint_name
uint16 component
float64 position
float64 velocity
float64 acceleration
