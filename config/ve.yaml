# Virtual-environment renderers (ROS 2 params file, one section per node `bam_ve_<kind>`).
# Defaults equal bam_virtual_env.params (a test checks it). Every VE is dissipative: the force it
# asks the device to apply on the hand, f_ve (N, bam_base), satisfies f_ve . pdot <= 0.
# Per-joint lists are in joint order [yaw, pitch, linear].

bam_ve_viscous:
  ros__parameters:
    time_origin_s: -1.0              # s; device time VE time runs from (-1: the first sample)
    # Paper eq. (13), Cartesian viscosity f_ve = -B_ve pdot, pdot = J(q) qdot.
    # Diagonal of B_ve in N*s/m; paper Sec. 4.1: 44 N*s/m (0.25 lb*s/in).
    damping_ns_per_m: [44.0, 44.0, 44.0]
    # "joint": entries are damping along (e_theta, e_phi, e_r), so [0.0, 44.0, 0.0] damps only
    # along the pitch direction (the single-axis trials of Fig. 4); "base": along (x, y, z).
    frame: "joint"

bam_ve_coulomb:
  ros__parameters:
    time_origin_s: -1.0              # s; device time VE time runs from (-1: the first sample)
    # Paper eq. (14), J^T f_ve = -C_ve(t) sign(qdot), C_ve diagonal and sinusoidal in time:
    # c_i(t) = offset_i + amplitude_i * sin(2 pi frequency_hz_i t + phase_rad_i)
    # Units per entry [N*m, N*m, N]; offset >= |amplitude| keeps C_ve >= 0.
    # Defaults resemble Fig. 5: 1-6 N*m on pitch (and yaw), 4-20 N on the linear axis.
    amplitude: [2.5, 2.5, 8.0]      # amplitude_i of c_i(t): N*m, N*m, N
    offset: [3.5, 3.5, 12.0]        # offset_i of c_i(t): N*m, N*m, N (>= |amplitude_i|)
    frequency_hz: [0.2, 0.2, 0.2]   # frequency of c_i(t), Hz (Fig. 5: slower than the operator)
    phase_rad: [0.0, 0.0, 0.0]      # phase of c_i(t), rad
    # Smooth sign: sign(qdot_i) -> tanh(qdot_i / scale_i); units [rad/s, rad/s, m/s].
    sign_velocity_scale: [0.02, 0.02, 0.01]
    # Lever arm |J e_i| (r cos(phi), r, 1) below which axis i renders zero force
    # (J singular as r -> 0 or phi -> +-90 deg), in m.
    min_lever_arm_m: 0.05

bam_ve_wall:
  ros__parameters:
    time_origin_s: -1.0              # s; device time VE time runs from (-1: the first sample)
    # Brake-rendered plane wall: f_ve = -k d n while penetrating (d = (p - point).n < 0) and not
    # moving out (pdot.n <= 0); zero otherwise (brakes only resist).
    point_m: [0.6, 0.0, 0.0]          # a point of the plane, m, bam_base
    normal: [-1.0, 0.0, 0.0]          # unit outward normal (into free space), normalised on use
    stiffness_n_per_m: 2000.0         # k, N/m
    max_force_n: 200.0                # cap, N (BAM: 200 N maximum resistance at 1 m, Sec. 2)
    # shape: "plane" (point_m, normal above), "box" (free space inside [box_min_m, box_max_m]) or
    # "cylinder" (free space inside radius cylinder_radius_m about the axis through
    # cylinder_point_m along cylinder_axis); the same rule with d = distance to the limit.
    shape: "plane"
    box_min_m: [0.3, -0.5, -0.5]      # box corner, m, bam_base
    box_max_m: [0.9, 0.5, 0.5]        # opposite corner, m, bam_base
    cylinder_point_m: [0.0, 0.0, 0.0] # a point of the cylinder axis, m, bam_base
    cylinder_axis: [0.0, 0.0, 1.0]    # axis direction, normalised on use
    cylinder_radius_m: 1.0            # radius of the free region, m

bam_ve_free:
  # Free motion, f_ve = 0: no parameters of its own.
  ros__parameters:
    time_origin_s: -1.0              # s; device time VE time runs from (-1: the first sample)
