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
  delta_base_kg: {value: 0.46, source: paper, reason: "technical report: manipulator mounting base (rigid on the vehicle)"}
  proximal_kg: {value: 0.06, source: paper, reason: "technical report: aluminium proximal link, each"}
  platform_kg: {value: 0.125, source: paper, reason: "technical report: end-effector platform"}
  distal_kg: {value: 0.010, source: paper, reason: "Sec. II-B: distal links 10 g (rod pair of one chain)"}
  elbow_kg: {value: 0.005, source: assumed, reason: "Sec. II-B calls elbow parts small; a machined hinge block"}
  wrist_kg: {value: 0.005, source: assumed, reason: "Sec. II-B calls wrist parts small; a machined hinge block"}
  proximal_com_fraction: {value: 0.4, source: assumed,
    reason: "proximal CoM along the link, nearer the servo horn (tapered link with horn clamp)"}
  proximal_width_m: {value: 0.03, source: assumed, reason: "link cross-section for its box inertia"}
  platform_radius_m: {value: 0.035, source: assumed, reason: "platform inertia as a disc slightly larger than r_T"}
  platform_thickness_m: {value: 0.01, source: assumed, reason: "platform disc thickness for its inertia"}
  hinge_radius_m: {value: 0.01, source: assumed, reason: "elbow and wrist blocks as 1 cm spheres for their inertia"}
  hinge_com_offset_m: {value: 0.005, source: assumed,
    reason: "CoM of elbow/wrist blocks off their hinge axis (the small CoM shift Sec. II-B neglects)"}

vehicle:
  mass_kg: {value: 4.585, source: public, reason: "omnidirectional tilt-rotor hexacopter model, airframe with tilt units"}
  inertia_kgm2: {value: [0.0689, 0.0431, 0.105], source: public, reason: "principal inertia diag(xx, yy, zz) about the CoG"}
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
    reason: "motor rotor inertia reflected through the 212.6:1 gear train (order of J_rotor * N^2)"}
  kp_Nm_per_rad: {value: 20.0, source: assumed,
    reason: "internal position P gain in SI; stiff enough to hold the arm under 1 g with < 1 deg sag"}
  ki_Nm_per_rad_s: {value: 20.0, source: assumed, reason: "internal integral gain removing the gravity sag in ~1 s"}
  kd_Nms_per_rad: {value: 0.3, source: assumed, reason: "internal derivative gain, about critical damping with the reflected inertia"}
  viscous_Nms_per_rad: {value: 0.02, source: assumed, reason: "gear-train viscous friction"}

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
