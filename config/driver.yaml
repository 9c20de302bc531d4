# BAM driver — ROS 2 params file, node bam_driver: DriverCore's settings
# (bam_driver.driver_core.DriverParams) and the node's own (bam_driver.node_settings.DriverNodeSettings).
# Every key is a field of one of them and every value its default (a test checks they agree); all are
# fixed at start-up (read-only parameters). Ranges and meanings: docs/CONFIG.md. Not restated here:
# guard.* (the passivity guard's own file, config/guard.yaml).
# Actuators (brake_yaw, brake_pitch, brake_linear, motor_linear), N*m at the shafts.
bam_driver:
  ros__parameters:
    rate_hz: 1000.0                       # Hz; control/sampling rate (paper 4.1: 1 kHz)
    command_timeout_s: 0.02               # s; older commands are stale -> safe command (= controller sensor_timeout_s)
    command_stamp_tolerance_s: 0.02       # s; commands stamped this much after the newest sample are rejected (future)
    safe_brake_torque_nm: [0.0, 0.0, 0.0] # N*m; brakes when commands stop: 0 = free passive device (driver_core docstring)
    motor_torque_limit_nm: 0.13           # N*m; |motor| above this -> rejected command (Faulhaber 3257 clamp; the driver's own limit, like its guard)
    brake_max_torque_nm: 1.7              # N*m; brake command above this -> rejected (Placid B15 saturation)
    tare_samples: 500                     # samples averaged for the F/T bias (0.5 s at 1 kHz)
    tare_max_speed: [0.02, 0.02, 0.01]    # rad/s, rad/s, m/s; tare refused while any joint is faster
    velocity_window: 15                   # samples; least-squares slope window (7 ms delay, ~30 Hz -3 dB at 1 kHz)
    # The passivity guard's settings (guard.*) are in config/guard.yaml, its own independent copy,
    # read once at start-up; the read-only parameters guard.* override them (-p guard.kc_max:=0.6).

    # Node settings (bam_driver.node_settings.DriverNodeSettings); '' = the default named in the comment.
    backend: "sim"                        # sim (simulated BAM) | can (the real device, or sim_firmware, over python-can)
    can_map: ""                           # can: frame map path ('' = config/can_map.yaml)
    can_interface: ""                     # can: python-can interface of every channel, e.g. socketcan ('' = the map's)
    can_channel_main: ""                  # can: main bus channel, e.g. can0 ('' = the map's)
    can_channel_ft: ""                    # can: F/T bus channel, e.g. can1 ('' = the map's)
    can_stall_cycles: 0                   # cycles; host-loop stall fault (0 = the map's faults.stall_cycles)
    can_reply_timeout_s: 2.0              # s; can + lockstep: longest wait for a cycle's encoder frame and ATI replies
    can_ft_bias_free: false               # can: the F/T reads with no bias (sim_firmware only; the real ATI needs ~/tare before the static assist)
    sim_config: ""                        # sim backend: sim.yaml path ('' = config/sim.yaml)
    seed: 0                               # simulation seed
    operator_enabled: true                # sim: the operator model pushes the grip (false: device at rest)
    lockstep: false                       # simulated time on /clock; each step waits for the command answering it
    lockstep_timeout_s: 0.5               # s; lockstep: longest wait for that command (a timeout is counted)
    lockstep_max_speed: 0.0               # x real time; lockstep: at most this fast (0 = as fast as the graph answers)
    lockstep_startup_timeout_s: 60.0      # s; lockstep: longest wait for the first answer (graph coming up)
    lockstep_end_s: 0.0                   # s sim time; lockstep: the last sample is the first stamped at or after this; then the driver holds (0 = no end)
    lockstep_wait_subscribers: 1          # lockstep: /bam/joint_states subscriptions to wait for before the first step
    lockstep_wait_recorder: false         # lockstep: hold the first sample until a recorder has written it on every stream (/bam/recorder/progress)
    lockstep_recorder_window_s: 1.0       # s sim time; lockstep: at most this far ahead of a recorder's progress (0 = never wait)
    lockstep_recorder_stall_s: 10.0       # s; lockstep: a recorder without progress this long is no longer waited for
    actuator_state_decimation: 10         # cycles; /bam/actuator_state every this many cycles (100 Hz at 1 kHz)
    realtime_priority: 0                  # SCHED_FIFO priority of the loop thread (0 = normal scheduling)
    autostart: true                       # managed node: configure + activate at start (false: wait for `ros2 lifecycle set` or the launch files' events)
    expected_commander: "bam_controller"  # the one node allowed to publish /bam/command (one-commander rule)
    # The brakes' torque -> coil current table (bam_driver.brake_lut), used the same way by every backend
    # (sim: before the simulated brakes; can: the brake board's brake_cmd). Measured on a slowly rising
    # current sweep after conditioning cycles (docs/REAL_DEVICE.md "Brake table"); here by `bam brake-lut --write`
    # on the simulated B15 (config/sim.yaml plant.brake). Torques at the brake shaft, ascending.
    brake_lut:
      torque_nm: [0.0143, 0.0255, 0.1044, 0.2228, 0.3452, 0.4659, 0.5839, 0.6982, 0.8088, 0.9147, 1.0157, 1.1115, 1.202, 1.2872, 1.3667, 1.4408, 1.5098, 1.5734, 1.6323, 1.6862, 1.7334] # N*m; table torques (first = the drag at 0 A)
      current_a: [0.0, 0.025, 0.05, 0.075, 0.1, 0.125, 0.15, 0.175, 0.2, 0.225, 0.25, 0.275, 0.3, 0.325, 0.35, 0.375, 0.4, 0.425, 0.45, 0.475, 0.5] # A; coil currents for them
