"""Control: heading controllers (SAC policy, proportional) and the PersonFollower."""
