"""The 2D simulator: kinematics, LiDAR, camera visibility, the walking person and the world step."""
