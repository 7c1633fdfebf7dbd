# The printed marker as one picture shows it: its four corners, found where its edges meet, in the
# marker's own order (the black square's top left, top right, bottom right, bottom left as
# printed), and how far to trust them. Published for every picture in which the marker is found,
# blurred ones included (edge_width_px says so); marker/pose only for the sharp ones.
std_msgs/Header header   # the picture's stamp; frame_id: the camera's optical frame
int32 marker_id          # the ArUco id (DICT_4X4_50)
float64[8] corners_px    # u0 v0 u1 v1 u2 v2 u3 v3: pixels as the picture shows them (distorted; 0 = the first column's / row's centre)
float64 noise_px         # the corners' 1-sigma per coordinate that marker/pose's covariance assumes, pixels
float64 residual_px      # rms of the corners against the fitted pose's projection, pixels
float64 edge_width_px    # how wide the black-white edges are smeared, pixels (blur; above 4 the picture is not measured)
bool measured            # false: too blurred, no marker/pose from this picture
