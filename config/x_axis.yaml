# ROS parameters of the X-axis rig for `nanopos run nanopos_rig rig --ros-args
# --params-file config/x_axis.yaml -r __ns:=/x` (or ros2 run): seed 000 X axis, 0.2 V step.
/x/rig:
  ros__parameters:
    plant_preset: seed000_x
    sample_rate_hz: 30000.0
    block_size: 30
    duration_s: 1.0
    pacing: realtime
    sensor_noise_std_v: 1.0e-4
    reference: '{"kind": "step", "amplitude_v": 0.2, "start_s": 0.001}'
