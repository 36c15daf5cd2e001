# System A controller settings (seed 001, Sec. III): delta servo IK (Eq. 6) / velocity mode (Eq. 7-8)
# and the base inverse dynamics + PID with the coupling feed-forward (Eq. 10-13).
# The paper gives the structure and the 200 Hz rate; it publishes no gains or filter settings, so those
# are ours (assumed), chosen once on the default plant and shared by every experiment and arm mode.
name: delta_omav_control

scheme: decoupled  # decoupled (the paper, Sec. III) or whole_body (one QP over base, arm and unit forces)

rate_hz: {value: 200.0, source: paper, reason: "Sec. V-A: state estimation, control and servo feedback at 200 Hz"}

base:
  # Eq. (11): per-axis PID on the base pose error, as accelerations (the gains multiply e_B of Eq. 12-13)
  kp_position_s2: {value: [36.0, 36.0, 36.0], source: assumed,
    reason: "6 rad/s position bandwidth, well below the ~30 rad/s of the rotor and tilt lags"}
  kd_position_s: {value: [10.8, 10.8, 10.8], source: assumed, reason: "damping ratio 0.9 at 6 rad/s"}
  ki_position_s3: {value: [20.0, 20.0, 20.0], source: assumed,
    reason: "removes a 10 N push in about 2 s while keeping the PID phase margin above 45 deg"}
  kp_attitude_s2: {value: [144.0, 144.0, 144.0], source: assumed,
    reason: "12 rad/s attitude bandwidth: twice the position loop, below the actuator lags"}
  kd_attitude_s: {value: [21.6, 21.6, 21.6], source: assumed, reason: "damping ratio 0.9 at 12 rad/s"}
  ki_attitude_s3: {value: [60.0, 60.0, 60.0], source: assumed,
    reason: "removes the arm's CoM torque offset in about 2 s"}
  integral_limit_linear_m_s2: {value: 4.0, source: assumed,
    reason: "anti-windup: the integral may contribute at most this acceleration (10 N push is 2 m/s^2)"}
  integral_limit_angular_rad_s2: {value: 20.0, source: assumed,
    reason: "anti-windup: at most this angular acceleration (covers the arm's CoM torque with margin)"}

arm:
  nominal_point_m: {value: [0.0, 0.0, 0.24], source: assumed,
    reason: "EE point in F_D at the centre of the heights where a 0.2 m cube fits (Delta.cube_centre_range: 0.234-0.244 m)"}
  kp_velocity_mode_s: {value: [40.0, 40.0, 40.0], source: assumed,
    reason: "K_P^D of Eq. (7): 40 rad/s per rad corrects joint drift within a few 5 ms cycles"}
  projection_iterations: {value: 30, source: assumed,
    reason: "bisection steps projecting an unreachable EE target onto the workspace boundary (1e-9 of the segment)"}

estimation:
  # Sec. III-B: accelerations come from the accelerometer and from differentiated gyro and servo rates,
  # low-pass filtered (the delay the paper blames for the loss of compensation near 2 Hz)
  accel_cutoff_hz: {value: 10.0, source: assumed,
    reason: "second-order Butterworth cutoff on accelerometer and differentiated rates: noise ~1 rad/s^2, 2 Hz phase lag ~17 deg"}

compensation:
  mode: measured   # none (delta = 0), static (arm weight only), measured (paper), reference (planned accelerations)
  model: simplified  # arm body set used for delta: simplified (Sec. II-B) or complete

allocation:
  method: "qp:daqp"  # pinv, or qp:<solver> with any qpsolvers name installed here
  # true adds the tilt-rate sectors of Omav.allocate_qp; with estimate noise the sectors bind every few
  # cycles and the exact wrench is then met by near-zero rotor speeds the motors cannot follow, so off
  tilt_rate_limit: false

whole_body:
  # The whole-body QP (qpsoft/control/aerial/whole_body.py, beyond the paper). Chosen once, before any
  # comparison run, from the bandwidths of the decoupled controller and the servo's limits.
  ee_kp_s2: {value: [225.0, 225.0, 225.0], source: assumed,
    reason: "EE task bandwidth 15 rad/s: above the base's 6 rad/s (the arm is the faster actuator), well below the servo's ~100 rad/s"}
  ee_kd_s: {value: [27.0, 27.0, 27.0], source: assumed, reason: "damping ratio 0.9 at 15 rad/s"}
  posture_kp_s2: {value: 36.0, source: assumed, reason: "arm returns to its nominal point at the base's 6 rad/s bandwidth"}
  posture_kd_s: {value: 10.8, source: assumed, reason: "damping ratio 0.9 at 6 rad/s"}
  weight_ee: {value: 1.0, source: assumed, reason: "the EE task leads: unit weight on its m/s^2 residual"}
  weight_base_linear: {value: 0.3, source: assumed,
    reason: "the base's position task yields to the EE task (weight^2 = 0.09 of it), so the arm takes the fast part of an EE error"}
  weight_base_angular: {value: 1.0, source: assumed, reason: "attitude is not shared with the arm: as strong as the EE task"}
  weight_posture: {value: 0.015, source: assumed,
    reason: "a weak pull to the nominal point, 0.1 of the EE weight in EE units (J_D is about 0.15 m/rad): resolves the base/arm redundancy slowly"}
  horizon_s: {value: 0.1, source: assumed,
    reason: "braking horizon of the servo-range and workspace rows: the servo stops from full speed within it at the acceleration bound"}
  servo_accel_max_rad_s2: {value: 200.0, source: assumed,
    reason: "servo acceleration bound: the arm's ~2e-3 kg m^2 per servo at 200 rad/s^2 needs 0.4 N m, with the gravity load well inside the 3 N m stall torque"}
  workspace_half_width_m: {value: 0.1, source: assumed,
    reason: "half of the 0.2 m cube that fits about the nominal point (arm.nominal_point_m)"}

# Measurement gate of the state estimate (qpsoft/control/aerial/gate.py). Every motion bound is physics,
# from the robot file delta_omav.yaml (rotor thrust, inertia, the servo's data sheet), with a margin;
# the noise allowances come from its sensing section. None was fitted to a closed-loop run.
measurement_gate:
  rotation_tol: {value: 1.0e-4, source: assumed,
    reason: "max |R^T R - I| of the estimated attitude: a unit-quaternion estimate is orthonormal to ~1e-12, a mirrored axis or a scaled matrix is off by > 1e-2"}
  servo_range_margin_deg: {value: 10.0, source: assumed,
    reason: "encoder readings this far past the servo range (delta.q_min_rad, q_max_rad) are not physical: 10 deg is far above the 0.09 deg encoder noise and the gear compliance"}
  max_servo_rate_rad_s: {value: 20.0, source: assumed,
    reason: "physics: 2.5 x the XM430-W210 no-load speed (servo.no_load_speed_rad_s = 7.9 rad/s in delta_omav.yaml), its speed limit under drive; back-driven by the arm it overshoots that by far less"}
  max_base_acceleration_m_s2: {value: 80.0, source: assumed,
    reason: "physics: all twelve rotors at vehicle.rotor_speed_max_rad_s give 12 k_f w_max^2 = 250 N, 52 m/s^2 on the 4.82 kg vehicle with arm; with gravity, air drag and a 10 N push at most 64 m/s^2; 1.25 x that"}
  max_base_angular_acceleration_rad_s2: {value: 2000.0, source: assumed,
    reason: "physics: the units' full thrust (41.6 N each at 0.3 m) gives at most 43 N m about y over 0.041 kg m^2 (airframe and delta base), 1050 rad/s^2, the largest axis; with the arm's reaction (3 servos at 3 N m stall) 1300 rad/s^2; 1.5 x that"}
  position_noise_allowance_mm: {value: 5.0, source: assumed,
    reason: "on top of the motion bound: the difference of two 0.5 mm RMS position estimates (sensing.position_noise_m) exceeds 5 mm in norm with probability < 1e-10"}
  velocity_noise_allowance_m_s: {value: 0.1, source: assumed,
    reason: "on top of the acceleration bound: two 0.01 m/s RMS velocity estimates (sensing.velocity_noise_m_s) differ by 0.1 m/s in norm at > 7 sigma"}
  attitude_noise_allowance_deg: {value: 2.0, source: assumed,
    reason: "on top of the rate bound: two 0.1 deg RMS attitude estimates (sensing.attitude_noise_rad) differ by 2 deg at > 10 sigma"}
  rate_noise_allowance_rad_s: {value: 0.5, source: assumed,
    reason: "on top of the angular-acceleration bound: gyro white noise 0.005 rad/s plus the twelve rotors' vibration (0.01 rad/s each) stay below 0.05 rad/s per axis; 0.5 rad/s is > 10 sigma"}
  servo_noise_allowance_deg: {value: 1.0, source: assumed,
    reason: "on top of the servo speed bound: two encoder readings of 0.086 deg RMS noise (sensing.servo_position_noise_rad) differ by 1 deg at > 8 sigma"}
  jump_horizon_s: {value: 0.05, source: assumed,
    reason: "ten 200 Hz periods: the bounds grow with the elapsed time up to this, and a stamp more than this after the newest is rejected (a future stamp); a longer real gap is re-acquired through the safe state"}
  reject_limit: {value: 5, source: assumed,
    reason: "5 consecutive rejects (25 ms) enter the safe state: holding a command with up to ~5 m/s^2 of demand that long moves the base < 2 mm; a longer loss needs the hover command"}
  recover_frames: {value: 3, source: assumed,
    reason: "3 consecutive frames, each later than and within the jump bound of the one before, end the safe state: an isolated outlier cannot, a real estimate does in 15 ms"}

# Protocols of the Sec. V experiments (qpsoft/experiments/aerial_*.py). The paper fixes the shapes and sizes;
# durations, windows and the excitation of the validation run are not given, so those are ours.
experiments:
  seed: {value: 0, source: assumed, reason: "base seed of every experiment's noise (each run offsets it)"}
  disturbance:
    pitch_max_deg: {value: 45.0, source: paper, reason: "Sec. V-B.1: base pitching arc up to 45 deg"}
    force_N: {value: 10.0, source: paper, reason: "Sec. V-B.1: 10 N virtual force on the base along x of F_W"}
    phases_s: {value: [2.0, 8.0, 8.0, 8.0, 4.0], source: assumed,
      reason: "hover, pitch up, hold at 45 deg, pitch down, hold (Fig. 5 spans about 30 s)"}
    force_windows_s: {value: [[4.0, 7.0], [12.0, 15.0], [20.0, 23.0]], source: assumed,
      reason: "one 3 s push while pitching up, one at 45 deg, one pitching down (Fig. 5 red blocks)"}
  cube:
    edge_m: {value: 0.1, source: paper, reason: "Sec. V-B.2: edges of a 0.1 m cube"}
    edge_times_s: {value: [1.0, 0.5], source: paper, reason: "Sec. V-B.2: 1 s and 0.5 s per edge, stopping at each vertex"}
    settle_s: {value: 2.0, source: assumed, reason: "hover before the first edge"}
  chirp:
    f_start_hz: {value: 0.5, source: paper, reason: "Sec. V-C.2: chirp from 0.5 Hz"}
    f_end_hz: {value: 2.0, source: paper, reason: "Sec. V-C.2: chirp to 2 Hz"}
    amplitude_m: {value: 0.1, source: paper, reason: "Sec. V-C.2: 0.1 m amplitude"}
    duration_s: {value: 20.0, source: assumed, reason: "linear sweep duration (Fig. 9 spans about 20 s)"}
    ramp_s: {value: 1.0, source: assumed, reason: "smooth amplitude fade in and out so the EE trajectory is smooth to acceleration"}
    settle_s: {value: 1.0, source: assumed, reason: "hover before the sweep"}
  validation:
    duration_s: {value: 27.0, source: paper, reason: "Table I: 27 s at 200 Hz"}
    edge_time_s: {value: 0.5, source: paper, reason: "Sec. V-C.1: fast cube for the EE while the base moves"}
    base_amplitude_m: {value: 0.03, source: assumed, reason: "hand-like base translation per axis, keeps the cube inside the workspace"}
    base_angle_deg: {value: 10.0, source: assumed, reason: "hand-like base rotation amplitude about a fixed tilted axis"}
    base_frequencies_hz: {value: [0.31, 0.53, 0.87, 1.37], source: assumed,
      reason: "incommensurate frequencies of the base excitation (hand motion is below 2 Hz)"}
    ft_force_noise_N: {value: 0.05, source: assumed, reason: "6-axis F/T sensor force noise per sample at 200 Hz"}
    ft_torque_noise_Nm: {value: 0.002, source: assumed, reason: "6-axis F/T sensor torque noise per sample at 200 Hz"}
