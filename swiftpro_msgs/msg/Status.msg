# On/off command, as in the maker's ROS 1 swiftpro/status (attach, pump, gripper).
uint8 status   # 1 = attach / on / close, 0 = detach / off / open
