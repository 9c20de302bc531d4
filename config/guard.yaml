# The driver's passivity guard on the motor (bam_driver.passivity_guard.GuardParams): its OWN copy of
# what it needs to know about the linear axis, read once when the driver starts (fixed for the session;
# the driver's read-only parameters guard.* override single keys: -p guard.fc_hat_n:=...).
# INDEPENDENT ON PURPOSE: the guard never reads the controller's values (config/controller.yaml, its
# runtime parameters) nor the device description (config/device.yaml, which `bam identify --write`
# changes): a wrong controller estimate, or a wrong identification, must not weaken the layer that keeps
# the device passive. Equal to Table I and the device description today; change it only deliberately,
# after reviewing a new identification (docs/REAL_DEVICE.md).
# The motor may only hold gravity and cancel friction along the motion, at most Kc_max*Fc + B*|rdot|;
# an energy tank charged by under-estimated friction dissipation scales compensation down when empty.
guard:
  enabled: true                   # off only for tests of the guard itself
  fc_hat_n: 15.81                 # N; Coulomb estimate, Table I
  b_hat_nspm: 7.59                # N*s/m; viscous estimate, Table I
  alpha_spm: 19.72                # s/m; sigmoid constant of (1), Table I
  sigma2_n2: 5.47                 # N^2; residual variance, Table I (tank credits Fc - 2*sigma)
  kc_max: 0.704                   # largest Coulomb gain let through: the passivity bound (6)
  fs_hat_n: 12.25                 # N; breakaway force at rest, identified at the friction trial's reversals (0 = no static assist)
  static_gain_max: 0.71           # largest static-friction assist gain let through (bound 1 - 2*sigma_s/Fs^)
  static_speed_mps: 0.01          # m/s; the static assist allowed fades out linearly by this speed
  static_band_n: 2.0              # N; user push along r (tared F/T x) lent the whole static assist
  mass_kg: 3.56                   # kg; linear joint + end effector (gravity hold m*g*sin(phi)), Sec. 2.2
  gravity_mps2: 9.81              # m/s^2
  km_m: 0.002125                  # m; motor N*m per N along r (pulley radius / 4:1) (confirm)
  dissipation_b_fraction: 0.8     # the tank credits this fraction of B*rdot^2 (an under-estimate)
  tank_max_j: 2.0                 # J; energy tank capacity
  tank_initial_j: 0.5             # J; tank level at start
  tank_low_j: 0.25                # J; below this the compensation is scaled down linearly to 0 (below the initial level: a full start is not a soft landing)
