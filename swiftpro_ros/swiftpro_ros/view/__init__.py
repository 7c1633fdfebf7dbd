"""The live 3D view in a browser (viser): the scene of each arm, with no ROS in it."""
