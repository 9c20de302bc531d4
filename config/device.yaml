# BAM device description: what the lab knows of its device, the one source of these values
# (bam_msgs_py.device.DeviceDescription). The controller's defaults (bam_control.params:
# fc_hat_n, b_hat_nspm, alpha_spm, sigma2_n2, mass_kg, schedule_mass_kg, the gearings and torque clamps),
# identification and the batch tools, and the URDF's masses read it; no other file restates them. `bam identify --write` puts newly identified Table I estimates here.
# Not here: the simulated plant's true parameters (config/sim.yaml `plant`, the simulator's truth,
# equal to these today by design) and the driver's passivity guard's own copy (config/guard.yaml,
# independent on purpose). Paper: "Interaction Control for a Brake Actuated Manipulator".
# Linear-axis friction model (1), identified on the friction trial with compensation off
# (bam identify; paper Table I; Sec. 2.2).
fc_hat_n: 15.81                 # N; Coulomb estimate Fc^ of (1), Table I
b_hat_nspm: 7.59                # N*s/m; viscous estimate B^ of (1), Table I
alpha_spm: 19.72                # s/m; sigmoid slope alpha of (1), Table I
sigma2_n2: 5.47                 # N^2; residual variance sigma^2 of F_tot - F^_tot, (4)/(6), Table I
# Masses.
linear_mass_kg: 3.56            # kg; effective mass m of the linear joint + end effector, Sec. 2.2 (from [3]), (8)
moving_mass_kg: 3.56            # kg; point mass at the grip whose m*r^2 grows the revolute inertia (assumed = linear mass; confirm)
# Gearings: actuator-shaft torque per joint effort (docs/ARCHITECTURE.md "Actuators").
kb_yaw: 0.008333333333333333    # N*m/N*m; Kb yaw of (9): brake N*m per joint N*m, cable drive 1/120 (confirm)
kb_pitch: 0.008333333333333333  # N*m/N*m; Kb pitch of (9): brake N*m per joint N*m, cable drive 1/120 (confirm)
kb_linear_m: 0.0085             # m; Kb linear of (9.b): brake N*m per belt N, pulley radius (confirm)
km_m: 0.002125                  # m; Km of (9.a): motor N*m per N along r, pulley radius / 4:1 gear (confirm)
# Actuator capacities.
motor_torque_limit_nm: 0.13     # N*m; motor torque clamp (Faulhaber 3257)
brake_torque_limit_nm: [1.69, 1.69, 1.69]  # N*m; brake torque clamps yaw, pitch, linear (Placid B15, 15 lb*in)
