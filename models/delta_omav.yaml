# System A: 3-DoF Clavel delta arm hanging below an omnidirectional tilt-rotor hexacopter.
# Every number is tagged: paper (seed 001), public (data sheets, public models), assumed (our choice,
# with a reason). Units are in the key names; qpsoft converts to SI on load.
name: delta_omav

delta:
  r_B_m: {value: 0.075, source: public, reason: "delta base radius: shoulder axes from the F_D origin"}
  r_T_m: {value: 0.028, source: public, reason: "end-effector plate radius: wrist points from the EE point"}
  l_P_m: {value: 0.156, source: public, reason: "proximal (servo) link length, shoulder to elbow"}
  l_D_m: {value: 0.243, source: public, reason: "distal parallelogram length, elbow to wrist"}
  q_min_rad: {value: -1.0471975511965976, source: public, reason: "servo range lower end -pi/3 (base hardware interference)"}
  q_max_rad: {value: 2.0943951023931953, source: public, reason: "servo range upper end 2pi/3 (base hardware interference)"}
  buffer_angle_deg: {value: 10.0, source: assumed,
    reason: "Sec. IV-B.3 buffer from the serial singularity; value not given, 10 deg keeps B well conditioned"}
  distal_swing_max_deg: {value: 45.0, source: assumed,
    reason: "out-of-plane swing of the parallelogram limited by its joints; typical delta parallelogram limit"}
  elbow_angle_max_deg: {value: 150.0, source: assumed,
    reason: "distal link folding back onto the proximal link collides beyond this elbow angle"}
  rod_spacing_m: {value: 0.04, source: assumed,
    reason: "spacing of the two parallelogram rods; sets their inertia about the link axis"}
  mount_offset_m: {value: [0.0, 0.0, -0.08], source: assumed,
    reason: "B_p_D: delta base 8 cm below the vehicle CoG (hangs below the airframe, Fig. 1)"}
  mount_rotation_x_deg: {value: 180.0, source: paper, reason: "Sec. II: F_D is rotated pi about the x axis of F_B"}

masses:
  # Sec. IV-B.2 states three totals: assembly with mounting base 0.72 kg, 0.28 kg of it moving, and the
  # 4.1 kg flying robot; and Sec. II-B the distal links' 10 g. The split of the rest between parts is ours.
  paper_manipulator_kg: {value: 0.72, source: paper,
    reason: "Sec. IV-B.2: complete manipulator assembly including the mounting base weighs 0.72 kg"}
  paper_moving_kg: {value: 0.28, source: paper,
    reason: "Sec. IV-B.2: of the 0.72 kg only 0.28 kg is moving relative to the base"}
  delta_base_kg: {value: 0.44, source: assumed,
    reason: "the paper's 0.72 kg assembly less its 0.28 kg moving part; holds the three servos (82 g each, public data sheet) and the mounting plate"}
  proximal_kg: {value: 0.045, source: assumed,
    reason: "apportionment of the paper's 0.28 kg moving mass: machined aluminium link with horn clamp, each"}
  platform_kg: {value: 0.091, source: assumed,
    reason: "apportionment of the paper's 0.28 kg moving mass: end-effector plate with its tool, the remainder after links and hinge blocks"}
  distal_kg: {value: 0.010, source: paper,
    reason: "Sec. II-B: distal links 10 g; read as the rod pair of one chain (the paper does not say per rod or per pair)"}
  elbow_kg: {value: 0.004, source: assumed,
    reason: "apportionment of the paper's 0.28 kg moving mass: Sec. II-B calls elbow parts small; a machined hinge block"}
  wrist_kg: {value: 0.004, source: assumed,
    reason: "apportionment of the paper's 0.28 kg moving mass: Sec. II-B calls wrist parts small; a machined hinge block"}
  proximal_com_fraction: {value: 0.4, source: assumed,
    reason: "proximal CoM along the link, nearer the servo horn (tapered link with horn clamp)"}
  proximal_width_m: {value: 0.03, source: assumed, reason: "link cross-section for its box inertia"}
  platform_radius_m: {value: 0.035, source: assumed, reason: "platform inertia as a disc slightly larger than r_T"}
  platform_thickness_m: {value: 0.01, source: assumed, reason: "platform disc thickness for its inertia"}
  hinge_radius_m: {value: 0.01, source: assumed, reason: "elbow and wrist blocks as 1 cm spheres for their inertia"}
  hinge_com_offset_m: {value: 0.005, source: assumed,
    reason: "CoM of elbow/wrist blocks off their hinge axis (the small CoM shift Sec. II-B neglects)"}

vehicle:
  mass_kg: {value: 4.1, source: paper,
    reason: "Sec. IV-B.2: 4.1 kg flying robot, without the manipulator: 0.28 / (4.1 + 0.72) = 5.8 % matches the paper's 'less than 6 %' moving share, 0.28 / 4.1 = 6.8 % would not"}
  inertia_kgm2: {value: [0.0616, 0.0385, 0.0939], source: assumed,
    reason: "principal inertia diag(xx, yy, zz) about the CoG of a public tilt-rotor hexacopter model (0.0689, 0.0431, 0.105 at 4.585 kg) scaled by 4.1 / 4.585, i.e. the same mass distribution at the paper's mass"}
  arm_length_m: {value: 0.300, source: public, reason: "distance from CoG to each tilt unit"}
  arm_yaw_offset_deg: {value: 30.0, source: public, reason: "tilt units at yaw 30 + k*60 deg"}
  thrust_constant: {value: 7.2e-6, source: public, reason: "rotor thrust k_f in N/(rad/s)^2"}
  rotor_speed_max_rad_s: {value: 1700.0, source: public, reason: "rotor speed limit"}
  motor_time_constant_s: {value: [0.0125, 0.025], source: public,
    reason: "first-order motor lag of the upper / lower rotor of a coaxial pair"}
  moment_constant_m: {value: [0.015, 0.005], source: public,
    reason: "rotor drag torque per unit thrust of the upper / lower rotor"}
  upper_spin_sign: {value: [1, -1, 1, -1, 1, -1], source: assumed,
    reason: "spin sense of each unit's upper rotor (lower one opposite), alternating so drag torques cancel in hover"}
  tilt_time_constant_s: {value: 0.03, source: assumed,
    reason: "tilt servo modelled first order; a hobby-class arm servo settles in ~0.1 s"}
  tilt_rate_max_rad_s: {value: 6.0, source: assumed,
    reason: "tilt servo slew limit (about 0.17 s per 60 deg, typical of the servo class)"}
  thrust_polygon_sides: {value: 16, source: assumed,
    reason: "the unit thrust disc |f| <= f_max enters the QP as an inscribed 16-gon (within 2 % of the disc)"}
  allocation_regularization: {value: 1.0e-6, source: assumed,
    reason: "small force-norm weight in the least-squares allocation QP so its solution is unique"}

servo:
  model: "Dynamixel XM430-W210"
  stall_torque_Nm: {value: 3.0, source: public, reason: "XM430-W210 stall torque at 12 V"}
  no_load_speed_rad_s: {value: 7.9, source: public, reason: "XM430-W210 no-load speed at 12 V (77 rpm)"}
  rotor_inertia_kgm2: {value: 8.0e-4, source: assumed,
    reason: "motor rotor inertia reflected through the 212.6:1 gear train, J_r N^2: J_r = 1.8e-8 kg m^2 (0.18 g cm^2), within the catalogue range of coreless motors of this servo's size; the data sheet gives none"}
  kp_Nm_per_rad: {value: 20.0, source: assumed,
    reason: "internal position P gain in SI; stiff enough to hold the arm under 1 g with < 1 deg sag"}
  ki_Nm_per_rad_s: {value: 20.0, source: assumed, reason: "internal integral gain removing the gravity sag in ~1 s"}
  kd_Nms_per_rad: {value: 0.3, source: assumed, reason: "internal derivative gain, about critical damping with the reflected inertia"}
  viscous_Nms_per_rad: {value: 0.02, source: assumed, reason: "gear-train viscous friction"}
  gear_ratio: {value: 212.6, source: public, reason: "XM430-W210 reduction ratio 212.6:1 (ROBOTIS data sheet)"}

truth:
  # The higher-fidelity arm that plays the measured coupling wrench (qpsoft.sim.delta_truth); no controller
  # model reads these keys. Masses come from the masses section; these give their distribution.
  proximal_outer_radius_m: {value: 0.006, source: assumed,
    reason: "proximal link as a machined aluminium tube of 12 mm outer diameter (Sec. IV-B.2: machined aluminium)"}
  proximal_inner_radius_m: {value: 0.0045, source: assumed, reason: "tube bore: 1.5 mm wall"}
  proximal_hub_fraction: {value: 0.2, source: assumed,
    reason: "share of the proximal mass in the servo-horn clamp at the shoulder; with the tube it puts the CoM at 0.4 l_P"}
  proximal_hub_radius_m: {value: 0.012, source: assumed, reason: "horn clamp as a 24 mm disc about the servo axis"}
  rod_outer_radius_m: {value: 0.003, source: assumed,
    reason: "distal rods as hollow carbon tubes (Sec. IV-B.2) of 6 mm outer diameter, two per chain"}
  rod_inner_radius_m: {value: 0.002, source: assumed, reason: "carbon tube bore: 1 mm wall"}
  hinge_block_size_m: {value: [0.012, 0.052, 0.012], source: assumed,
    reason: "elbow and wrist blocks as aluminium boxes spanning the 4 cm rod spacing plus two bearing housings"}
  passive_viscous_Nms_per_rad: {value: 1.0e-5, source: assumed,
    reason: "viscous drag of a small sealed ball bearing (Sec. IV-B.2: passive joints on ball bearings, minimal friction)"}
  passive_coulomb_Nm: {value: 2.0e-4, source: assumed,
    reason: "running torque of a small sealed ball bearing under a few newtons (seal drag dominates the rolling friction)"}
  friction_smoothing_rad_s: {value: 0.05, source: assumed,
    reason: "Coulomb friction as tanh(v / 0.05 rad/s): smooth through zero velocity, saturated for any real motion"}
  closure_half_length_m: {value: 0.01, source: assumed,
    reason: "a wrist hinge closed onto the platform as two coincident points 1 cm either side of the bar centre on its axis"}

environment:
  gravity_m_s2: {value: 9.81, source: assumed, reason: "standard gravity"}

sensing:
  position_noise_m: {value: 0.0005, source: assumed, reason: "motion-capture + MSF position estimate, 0.5 mm"}
  attitude_noise_rad: {value: 0.002, source: assumed, reason: "fused attitude estimate, about 0.1 deg"}
  velocity_noise_m_s: {value: 0.01, source: assumed, reason: "fused velocity estimate"}
  gyro_noise_rad_s: {value: 0.005, source: assumed, reason: "MEMS gyro white noise per sample at 200-400 Hz"}
  accel_noise_m_s2: {value: 0.05, source: assumed, reason: "MEMS accelerometer white noise per sample"}
  servo_position_noise_rad: {value: 0.0015, source: assumed, reason: "Dynamixel encoder resolution 4096 counts/rev"}
  servo_velocity_noise_rad_s: {value: 0.024, source: assumed, reason: "Dynamixel velocity report resolution 0.229 rpm"}

control:
  rate_hz: {value: 200.0, source: paper, reason: "Sec. V-A: estimation, control and servo feedback at 200 Hz"}
  plant_rate_hz: {value: 400.0, source: assumed, reason: "simulation step: twice the control rate"}

imperfections:
  # What makes the simulated vehicle as imperfect as a flying one (qpsoft.sim.imperfections). Fixed
  # before any evaluation run; no value here was chosen by looking at an experiment's result.
  vehicle_seed: {value: 1, source: assumed,
    reason: "seed of the per-vehicle draws (thrust-coefficient scatter, vibration directions): one vehicle for every run"}
  turbulence_altitude_m: {value: 1.5, source: assumed,
    reason: "flight height of the experiments; below the 10 ft floor of the MIL-F-8785C low-altitude model, which is then used at 10 ft"}
  turbulence_w20_m_s: {value: 7.72, source: public,
    reason: "MIL-F-8785C light turbulence: wind speed at 20 ft W20 = 15 kt; sigma_w = 0.1 W20"}
  mean_wind_m_s: {value: 6.6, source: public,
    reason: "MIL-F-8785C mean-wind profile W20 ln(h/z0) / ln(20/z0), z0 = 0.15 ft, at h = 10 ft; advects the frozen turbulence (Taylor)"}
  wind_heading_deg: {value: 30.0, source: assumed, reason: "mean wind direction from the x axis of F_W, off every cube edge"}
  drag_area_m2: {value: 0.08, source: assumed,
    reason: "C_D A of the hexacopter frame with six tilt units and the arm: about 0.08 m^2 frontal area at C_D near 1"}
  air_density_kg_m3: {value: 1.225, source: public, reason: "ISA sea-level air density"}
  latency_pose_s: {value: 0.010, source: assumed,
    reason: "motion capture to MSF pose and velocity: camera exposure, network and fusion, about two 200 Hz periods"}
  latency_imu_s: {value: 0.0025, source: assumed, reason: "IMU sample to controller: one driver read at 400 Hz"}
  latency_servo_s: {value: 0.005, source: assumed, reason: "servo feedback read over the bus once per 200 Hz cycle (Sec. V-A)"}
  gyro_bias_walk_rad_s_rt_s: {value: 1.0e-4, source: assumed,
    reason: "MEMS gyro bias random walk of the consumer class (about 0.3 deg/s after 100 s)"}
  accel_bias_walk_m_s2_rt_s: {value: 1.0e-3, source: assumed,
    reason: "MEMS accelerometer bias random walk of the consumer class (about 1 cm/s^2 after 100 s)"}
  thrust_scatter: {value: 0.03, source: assumed,
    reason: "standard deviation of thrust coefficients among nominally identical motor-propeller pairs, 3 %"}
  vibration_accel_m_s2: {value: 0.3, source: assumed,
    reason: "accelerometer vibration per rotor at hover speed from residual imbalance (twelve rotors: about 0.7 m/s^2 per axis together)"}
  vibration_gyro_rad_s: {value: 0.01, source: assumed, reason: "gyro vibration per rotor at hover speed from the same imbalance"}
  tilt_backlash_deg: {value: 1.0, source: assumed, reason: "gear backlash of a hobby-class tilt servo plus the tilt linkage, total dead band"}
