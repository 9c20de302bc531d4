# Interaction controller (bam_control) — ROS 2 params file, node bam_controller.
# Paper: "Interaction Control for a Brake Actuated Manipulator". Every number below is also the
# default of bam_control.params.ControllerParams (a test checks they agree); the device's values are
# not here but in config/device.yaml (the device description), which those defaults read.
# Joint vectors are (yaw, pitch, linear).
bam_controller:
  ros__parameters:
    mode: "on"                  # "on": control (10)-(12) + compensation; "off": open loop, Sec. 4.1
    mode_switch_after_s: 0.0    # s device time; a change of mode takes effect at the first sample stamped after it (0 = the next)
    restart_after_s: 0.0        # s device time; the state starts over as at start-up at the first sample stamped after it (0 = never)
    kp: [3.0, 3.2, 5.0]         # Kp of (10), dimensionless; Table III: [1, 1, 1] (retuned on the calibrated brakes, README)
    ki: [10.0, 9.75, 10.0]      # Ki of (10), 1/s; Table III: [5, 5, 10]
    kis: [31.0, 33.0, 51.0]     # Kis of (11.b), 1/s; must be >= Kp*Ki (Sec. 3.2); Table III: [6, 6, 11]
    eta: [0.25, 0.76, 0.25]     # eta of (11.a), Table III, dimensionless in [0, 1]
    delta: 3.0                  # effort bound delta of (9), N^2 (Sec. 2.3)
    kc: 0.704                   # compensation gain Kc of (2), dimensionless; passivity bound (6)
    # The device's values (Table I estimates fc_hat_n, b_hat_nspm, alpha_spm, sigma2_n2; mass_kg, schedule_mass_kg;
    # kb_yaw, kb_pitch, kb_linear_m, km_m; motor_torque_limit_nm, brake_torque_limit_nm) default to
    # config/device.yaml, the device description: not restated here (a -p or ros2 param set still overrides).

    # Static-friction assist at rest (beyond the paper): the motor lends static_gain*fs_hat_n to the user's push along r.
    fs_hat_n: 12.25             # breakaway force Fs^ at rest, identified at the friction trial's reversals (bam reproduce, control off), N; 0 = off (the paper)
    static_gain: 0.71           # K_s of the assist; at most the identified bound 1 - 2*sigma_s/Fs^ (0.715, seed 0)
    static_speed_mps: 0.01      # the assist fades out linearly by this linear speed, m/s
    static_band_n: 2.0          # user push along r that gets the whole assist, N
    gravity_mps2: 9.81          # g of (8)/(12), m/s^2
    free_threshold: 0.0         # free mode when u_i*(J^T A f_u)_i >= this, Sec. 3.2; N^2*m^2 / N^2
    ve_timeout_s: 0.05          # f_ve older than this counts as absent (free motion), s
    assembly: "auto"            # "auto" | "same_sample" | "newest_ve": auto = same_sample in lockstep, newest_ve in real time
    sensor_timeout_s: 0.02      # joint/wrench data older than this -> safe command, s
    allow_kc_above_bound: false # accept kc above the passivity bound (6)
    enable_ramp_s: 0.5          # on enable, brake and motor commands ramp in (smoothstep) over this, s; 0 = step
    # Release rule for brake-rendered walls (beyond the paper's sign test; "paper" = Sec. 3.2).
    release_rule: "paper"       # "paper": Sec. 3.2 sign test (free_threshold); "filtered": the rule below
    release_tau_s: 0.01         # filtered: low-pass time constant on the user force, s
    release_engage_n: 2.0       # filtered: re-engage when the filtered push against f_ve reaches this, N
    release_release_n: -0.5     # filtered: release after it stays <= this for the dwell (negative = pull), N
    release_dwell_s: 0.01       # filtered: dwell time below the release threshold before release, s
    free_speed_mps: 0.05        # free mode held off while the joint decelerates faster than this Cartesian speed, m/s (100 = never: the paper)
    # Brake-gain observer (beyond the paper): learns the fraction of the table torque each brake renders.
    brake_gain_tau_s: [0.0, 0.0, 0.25]  # per joint: time constant of the observer, s (0 = off: the driver's table taken as right)
    brake_gain_min_speed_mps: 0.05  # learn only while the joint moves faster than this, m/s
    brake_gain_floor_n: 5.0     # force floor of the observer's normalized step, N
    brake_gain_range: [0.1, 2.0]  # clamp of the estimates (min, max)
    # Inertia feed-forward (beyond the paper, Sec. 5): tau_ff = tau_ve + g*M(q)*qdd, resistance only.
    inertia_ff_gain: 0.0        # fraction of the arm's inertia M(q)*qdd in the feed-forward (0 = the paper's (10))
    derivative_filter_hz: 15.0  # bandwidth of the differentiator giving qdd, Hz
    # Inertia band (beyond the paper, Sec. 4.2): (11.a) widened by the arm's inertia effort M(q)|qdd|:
    # upper edge (1+eta)(|tau_ve| + g*M|qdd|) decelerating, lower edge eta*max(0, |tau_ve| - g*M|qdd|) accelerating.
    inertia_band_gain: [1.0, 1.25, 1.0]  # per joint g (0 = the paper's band)
    # Hysteresis compensation (beyond the paper, Sec. 3): inverse play on each brake command.
    brake_hysteresis_nm: [0.025, 0.025, 0.0]  # per brake: half-width w at the brake shaft, N*m (0 = off)
    # Open-loop fallback (beyond the paper): a brake that renders more than asked blends towards Kb*|tau_ve|.
    fallback_tau_s: [9.06, 9.06, 0.0]  # per joint: time constant of the brake-rendering residual, s (0 = off: the paper)
    fallback_onset: 0.426       # residual at which the blend towards the open loop starts
    fallback_full: 0.536        # residual at which the command is the open loop's
    fallback_start: 1.0         # residual a new brake starts at, fraction of fallback_full (1 = open loop's command; 0 = no evidence: the loop's)
    fallback_entry_s: 0.15      # after each entry (J^T f_ve from 0 to nonzero after fallback_entry_after_s of free space) the loop's own command for this long, residual not updated, s (0 = off)
    fallback_entry_after_s: 0.05  # free space (J^T f_ve = 0 or no VE) before a contact that makes it an entry, s
    fallback_floor_n: 5.0       # force floor of the residual's normalization, N
    # Gain scheduling over r by the parallel-axis theorem (Sec. 5; "none" = Table III everywhere).
    gain_schedule: "none"       # "none" | "inertia": Kp_i(q) = Kp_i * clamp(I_i(r_ref)/I_i(q))
    schedule_ref_radius_m: 0.76 # r_ref where scheduled gains equal Table III (Fig. 4 radius), m
    schedule_yaw_inertia0_kgm2: 0.6   # controller's yaw inertia estimate at r = 0, kg*m^2 (assumed)
    schedule_pitch_inertia0_kgm2: 0.5 # controller's pitch inertia estimate at r = 0, kg*m^2 (assumed)
    schedule_ratio_min: 0.2     # clamp of the inertia ratio, lower
    schedule_ratio_max: 1.0     # clamp of the inertia ratio, upper (1 = never above Table III)
