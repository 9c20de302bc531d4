# Trajectory task (bam_bringup.task_node) — ROS 2 params file, node bam_task.
# Its own settings (bam_bringup.task_settings.TaskSettings; a test checks every key and default).
# The trajectory it shows is the `trajectory` section of config/sim.yaml (also parameters of the node).
bam_task:
  ros__parameters:
    rate_hz: 100.0                    # Hz; /bam/target and /bam/markers publication rate
    sim_config: ""                    # sim.yaml giving the trajectory defaults ('' = config/sim.yaml)
    switch_after_s: 0.0               # s; a trajectory change holds from this device time, if still ahead (0: from now)
