# Parameters of the rldwa follower node (Nav2 style): `rldwa ros2 --params this.yaml`,
# `ros2 run rldwa_ros follower --ros-args --params-file this.yaml`, or the launch file.
rldwa_follower:
  ros__parameters:
    controller: omni-rl        # omni-rl | omni-p | omni-dwa | diff
    policy: ""                 # SAC policy .npz; "" = the shipped one
    map: ""                    # map_server YAML; "" = free space (the LiDAR's obstacles only)
    rate: 20.0                 # control rate, Hz (Nav2 controller_frequency)
    free_size: 40.0            # side of the free map without `map`, m
    world_frame: odom          # "map" with a map: then map -> odom from TF (AMCL) or initial_pose
    odom_frame: ""             # "" = the /odom header frame
    base_frame: ""             # "" = the /odom child frame (base_link, base_footprint)
    tf_wait: 0.25              # a message waits this long for its transform, s
    # initial_pose: [0.0, 0.0, 0.0]   # x, y, theta of the robot in the map at start
    robot:                     # rldwa config groups (rldwa.config): group.field parameters
      radius: 0.22
      max_vx: 0.6
      max_vy: 0.6
      max_omega: 1.5
      acc_lin: 1.5
      acc_ang: 3.0
    follow:
      truncate_distance: 1.0
      detection_timeout: 2.0
      stale_timeout: 0.5
    dwa:
      vx_samples: 20
      vy_samples: 5
      sim_time: 1.7
