"""Robot backends: the simulated robot (default), Zenoh and ROS (optional extras)."""
