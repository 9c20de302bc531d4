# Simulated BAM (bam_sim) and batch experiments: plain YAML, read with
# bam_sim.params.load_sim_params(). Unknown keys inside these sections are an error.
# The dataclass defaults in src/bam_sim/bam_sim/params.py equal this file (tested).
# Joint order (yaw, pitch, linear); actuator torques at the shafts (docs/ARCHITECTURE.md).
# "paper" = "Interaction Control for a Brake Actuated Manipulator"; [3] = its BAM dynamics reference.
# `plant` is the simulated device's TRUTH (what the simulator is), not the lab's estimates of its
# device (config/device.yaml, the device description the controller reads): equal today by design
# (Table I, Sec. 2.2), kept apart so a wrong estimate can be run against a right plant.

plant:
  linear_mass_kg: 3.56                # kg; effective mass of linear joint + end effector (paper 2.2, from [3])
  moving_mass_kg: 3.56                # kg; point mass at the grip for the revolute parallel-axis term (assumed = linear mass; confirm)
  yaw_inertia0_kgm2: 0.6              # kg·m²; yaw inertia at r = 0 (assumed; confirm from [3])
  pitch_inertia0_kgm2: 0.5            # kg·m²; pitch inertia at r = 0 incl. balancer (assumed; confirm from [3])
  coulomb_friction: [1.99, 1.99, 15.81] # N·m, N·m, N; linear = Table I F_c; revolute "<2 N·m" (paper 2.1): fitted to the control-off trials (bam calibrate, seed 0), yaw = pitch
  viscous_friction: [0.05, 0.05, 7.59] # N·m·s/rad, N·m·s/rad, N·s/m; linear = Table I B; revolute assumed
  friction_alpha_spm: 19.72           # s/m; linear sliding friction shape α of model (1), F_c(2/(1+e^(-α|v|))-1) (Table I)
  linear_static_friction_ratio: 0.798 # 1; breakaway capacity at rest s·(F_c + w) + brake, model (1) has none at v = 0: fitted to the control-off trials (bam calibrate, seed 0), Table I σ²
  linear_friction_noise_var_N2: 5.47  # N²; stationary variance of friction-magnitude noise w (Table I residual variance)
  linear_friction_noise_cutoff_hz: 5.0 # Hz; first-order low-pass band-limiting w (assumed; confirm)
  gravity_mps2: 9.81                  # m/s²; acts along r as -m g sin(pitch); pitch balanced by springs (paper 2.3) up to V_b below
  pitch_balance_moment_kgm: -0.0168   # kg·m; mu0 of the balancer residual V_b = g (mu0 + mu1 r) sin(phi) + kappa phi²/2 (bam_sim.plant); fitted to the control-off trials (bam calibrate, seed 0)
  pitch_balance_mass_kg: 0.18         # kg; mu1 of V_b: part of the moving mass the balancer misses (assumed: 5 % of the moving mass)
  pitch_balance_stiffness_Nmprad: -2.63 # N·m/rad; kappa of V_b; fitted to the control-off trials (bam calibrate, seed 0)
  q_min: [-1.5708, -0.7, 0.25]        # rad, rad, m; lower end stops (assumed; confirm on the device)
  q_max: [1.5708, 0.7, 1.25]          # rad, rad, m; upper end stops; r_max 1.25 m (paper Fig. 6), angles assumed
  q0: [0.0, 0.0, 0.76]                # rad, rad, m; initial configuration (r = 0.76 m as in paper Fig. 4)
  stop_stiffness: [20000.0, 20000.0, 50000.0] # N·m/rad, N·m/rad, N/m; end-stop springs (assumed)
  stop_damping: [400.0, 400.0, 500.0] # N·m·s/rad, N·m·s/rad, N·s/m; end-stop dampers (assumed)
  max_substep_s: 0.0005               # s; longest physics substep: 2 substeps per 1 ms control step (design choice)
  brake:                              # truth of current -> torque (bam_sim.brake); the driver's table is config/driver.yaml brake_lut
    rated_current_A: 0.5              # A; amplifier output limit, setpoints above are clamped (= brake_cmd range; confirm rated coil current)
    torque_per_amp_NmpA: 5.0          # N·m/A; slope of the linear region (assumed B15 curve; confirm with the lab's sweep)
    threshold_current_A: 0.02         # A; little torque below it, particles must chain (assumed; confirm)
    knee_width_A: 0.01                # A; width of the smooth threshold (assumed)
    saturation_torque_nm: 2.2         # N·m; asymptote; 1.7 N·m (B15 15 lb·in, paper 2.1: 200 N at 1 m) reached near 0.48 A (assumed)
    hysteresis_A: 0.02                # A; major-loop width in current, rising vs falling (hardware.md: hysteresis; size assumed)
    hysteresis_plays: 3               # play operators of the Prandtl-Ishlinskii hysteresis (design choice)
    time_constant_s: 0.02             # s; first-order lag, allowed 0.015-0.03 (paper 3: 15-25 ms)
    residual_drag_nm: 0.005           # N·m; drag at zero current (hardware.md: some drag; size assumed)
    torque_scale: [0.568, 0.568, 0.0761] # per unit yaw, pitch, linear: torque relative to the unit the table was measured on; fitted to the control-off trials (bam calibrate, seed 0), yaw = pitch
    kb: [0.008333333333333333, 0.008333333333333333, 0.0085] # brake N·m per joint N·m (1/120) / per N (m) (ARCHITECTURE.md; confirm)
  motor:
    km_m: 0.002125                    # m; motor N·m per N along r (ARCHITECTURE.md; confirm)
    torque_limit_nm: 0.13             # N·m at motor shaft (assumed 3257 limit; confirm)
    torque_constant_NmpA: 0.0401      # N·m/A; Faulhaber 3257 024CR-like kt (assumed; confirm)
    electrical_time_constant_s: 0.0003 # s; current-loop lag (assumed; confirm)
  sensors:
    encoder_counts_per_rev: 65536     # counts/rev joint side: 9.59e-5 rad (assumed; confirm)
    encoder_linear_resolution_m: 5.0e-06 # m per count on r (assumed; confirm)
    ft_force_range_N: [290.0, 290.0, 580.0] # ± N; ATI Mini45 SI-290-10 (hardware.md)
    ft_torque_range_nm: [10.0, 10.0, 10.0]  # ± N·m; ATI Mini45 SI-290-10 (hardware.md)
    ft_force_resolution_N: 0.0625     # N; 1/16 N quantization (assumed; confirm from certificate)
    ft_torque_resolution_nm: 0.002    # N·m; quantization (assumed; confirm from certificate)
    ft_force_noise_std_N: 0.1         # N; white noise std per force component (assumed)
    ft_torque_noise_std_nm: 0.002     # N·m; white noise std per torque component (assumed)

operator:
  stiffness_Npm: 400.0                # N/m; hand/arm stiffness about the equilibrium point (assumed; human arm range)
  damping_Nspm: 40.0                  # N·s/m; hand/arm damping (assumed)
  reaction_delay_s: 0.12              # s; visual reaction delay of the equilibrium point (assumed, 80-150 ms)
  max_force_N: 60.0                   # N; bound on the hand force norm (assumed)
  tremor_std_N: 0.3                   # N; band-limited tremor std per axis (assumed)
  tremor_cutoff_hz: 10.0              # Hz; tremor low-pass cut-off (assumed, physiological tremor band)
  tremor_sample_s: 0.001              # s; tremor generation grid (design choice)

trajectory:
  axis: pitch                         # yaw | pitch | linear; the oscillating dot's axis (paper 4.1)
  centre: [0.0, 0.0, 0.76]            # rad, rad, m; centre configuration, r = 0.76 m (paper Fig. 4)
  amplitude: 0.3                      # rad (yaw/pitch) or m (linear) (assumed)
  frequency_hz: 0.3                   # Hz; oscillation / sweep start frequency (assumed)
  sweep_to_hz: 0.3                    # Hz; sweep end frequency, = frequency_hz for a pure sinusoid (assumed)
  sweep_period_s: 20.0                # s; raised-cosine sweep period f0 -> f1 -> f0 (assumed)

# Batch validation protocol (bam_experiments.protocols; `bam experiment`, `bam reproduce`).
# Not read by load_sim_params. Per-trial `trajectory` mappings override the `trajectory` section
# above; per-trial `ve` mappings are bam_virtual_env parameters (config/ve.yaml keys).
protocol:
  settle_s: 3.0                       # s; initial interval discarded from every metric (operator catches the dot, integrators settle)
  quick_factor: 0.34                  # duration multiplier of `bam reproduce --quick`
  friction:                           # paper 2.2: linear joint back and forth at varying speeds, brakes off
    duration_s: 60.0                  # s
    trajectory: {axis: linear, centre: [0.0, 0.0, 0.75], amplitude: 0.3, frequency_hz: 0.1, sweep_to_hz: 0.6, sweep_period_s: 20.0}  # target dot (TrajectoryParams keys; overrides the trajectory section; assumed)
    speed_bins: [0.05, 0.1, 0.2, 0.4, 0.8]  # m/s; free-motion residual bins
  viscous:                            # paper 4.1/4.2, Fig. 4: 44 N*s/m Cartesian viscosity on one axis
    duration_s: 37.8                  # s; settle_s + 34.8 s analysed: the length the paper's Coulomb RMS and ITAE imply (bam_experiments.paper)
    pitch:                            # dot: 0.3 m of arc at r = 0.76 m (Fig. 4), 0.3 Hz: peak grip speed ~0.6 m/s, Fig. 4's velocity range
      trajectory: {axis: pitch, centre: [0.0, 0.0, 0.76], amplitude: 0.395, frequency_hz: 0.3, sweep_to_hz: 0.3}  # target dot (TrajectoryParams keys; overrides the trajectory section)
      ve: {damping_ns_per_m: [0.0, 44.0, 0.0], frame: joint}  # VE parameters (config/ve.yaml keys); paper 4.1 (44 N*s/m)
    linear:                           # dot: the same 0.3 m at 0.3 Hz along r
      trajectory: {axis: linear, centre: [0.0, 0.0, 0.75], amplitude: 0.3, frequency_hz: 0.3, sweep_to_hz: 0.3}  # target dot (TrajectoryParams keys; overrides the trajectory section)
      ve: {damping_ns_per_m: [0.0, 0.0, 44.0], frame: joint}  # VE parameters (config/ve.yaml keys); paper 4.1 (44 N*s/m)
  coulomb:                            # paper 4.2, Fig. 5: C_ve(t) sinusoidal at 0.2 Hz, the operator tracks the dot "at a different frequency" (0.3 Hz)
    duration_s: 37.8                  # s; as viscous
    pitch:
      trajectory: {axis: pitch, centre: [0.0, 0.0, 0.76], amplitude: 0.395, frequency_hz: 0.3, sweep_to_hz: 0.3}  # the viscous trial's dot
      ve: {amplitude: [0.0, 2.5, 0.0], offset: [0.0, 3.5, 0.0], frequency_hz: [0.2, 0.2, 0.2]}  # N*m; C_ve 1-6 N*m at 0.2 Hz (levels assumed: the paper gives none)
    linear:
      trajectory: {axis: linear, centre: [0.0, 0.0, 0.75], amplitude: 0.3, frequency_hz: 0.3, sweep_to_hz: 0.3}  # the viscous trial's dot
      ve: {amplitude: [0.0, 0.0, 8.0], offset: [0.0, 0.0, 15.81], frequency_hz: [0.2, 0.2, 0.2]}  # N; C_ve centred on the friction envelope F^c (Fig. 5's lines: "tracked even inside the friction envelope"), amplitude assumed
