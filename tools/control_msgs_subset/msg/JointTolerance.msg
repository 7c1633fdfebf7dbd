# How far one joint may stray from its setpoint. 0: not given (the server's default holds);
# -1: no bound at all.
string name
float64 position      # rad (revolute) or m (prismatic)
float64 velocity      # rad/s or m/s
float64 acceleration  # rad/s^2 or m/s^2
