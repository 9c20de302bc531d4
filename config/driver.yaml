# BAM driver (bam_driver.driver_core.DriverParams) — ROS 2 params file, node bam_driver.
# Every number is also the default of DriverParams (a test checks they agree).
# Actuators (brake_yaw, brake_pitch, brake_linear, motor_linear), N*m at the shafts.
bam_driver:
  ros__parameters:
    rate_hz: 1000.0                       # Hz; control/sampling rate (paper 4.1: 1 kHz)
    command_timeout_s: 0.02               # s; older commands are stale -> safe command (= controller sensor_timeout_s)
    safe_brake_torque_nm: [0.0, 0.0, 0.0] # N*m; brakes when commands stop: 0 = free passive device (driver_core docstring)
    motor_torque_limit_nm: 0.13           # N*m; |motor| above this -> rejected command (Faulhaber 3257 clamp)
    brake_max_torque_nm: 1.7              # N*m; brake command above this -> rejected (Placid B15 saturation)
    tare_samples: 500                     # samples averaged for the F/T bias (0.5 s at 1 kHz)
    tare_max_speed: [0.02, 0.02, 0.01]    # rad/s, rad/s, m/s; tare refused while any joint is faster
    velocity_window: 15                   # samples; least-squares slope window (7 ms delay, ~30 Hz -3 dB at 1 kHz)
