# ROS parameters of the reference node,
# generated from config/paper_volt.yaml by `python -m omni_msgs_config.ros.params_files`;
# do not edit (regenerate).
# Use: --ros-args --params-file THIS_FILE (same values as
# -p config_file:=config/paper_volt.yaml).
/**:
  ros__parameters:
    reference:
      type: circle
      radius: 0.5
      omega: 0.8
      yaw_rate: 0.5235987755982988
      initial_yaw: 0.0
      centre: [0.0, 0.0]
