# System S plant (the simulated truth the controllers face): parameters that only the simulator needs.
# Geometry, Table I stiffness, chamber and PRA ranges come from hpn_arm.yaml; this file adds the
# physics the controller's model leaves out. Every number is tagged: paper / public / assumed.
name: hpn_plant
arm_file: hpn_arm.yaml

arm:
  sub_elements: {value: 4, source: assumed,
    reason: "m >= 4 sub-elements per segment makes each segment a curve (midpoint rule on the arc) at a cost that keeps 60 Hz equilibria cheap"}
  segment_mass_kg: {value: [0.20, 0.16, 0.12, 0.10], source: assumed,
    reason: "TPU honeycomb (~1.2 g/cm3, ~12 % solid in a ~0.1 m envelope) plus mesh airbags and hoses; scaled with Table I wall thickness and length"}
  segment_radius_mm: {value: [55, 50, 45, 45], source: assumed,
    reason: "outer radius ~ Table I airbag size + wall; only used for the sub-element inertia (solid cylinder slices)"}
  end_effector_mass_kg: {value: 0.08, source: assumed,
    reason: "distal cap, tool flange and the motion-capture rigid body"}
  end_effector_com_mm: {value: 15.0, source: assumed, reason: "centre of the distal cap, along the tool axis"}
  payload_com_mm: {value: 30.0, source: assumed,
    reason: "a payload hangs just beyond the flange; along the tool axis"}
  axial_stiffness_N_per_mm: {value: [14.7, 13.6, 13.6, 7.95], source: assumed,
    reason: "beam relation k_a = 2 k_b / r^2 (thin ring, r = Table I airbag size); matches the ~4 x 3 bar x 1e-3 m2 chamber force over the Table I elongation"}
  stiffness_pressure_gain: {value: 0.4, source: assumed,
    reason: "k(p_mean) = k_ref (1 + c (p_mean - 1.5 bar)/1.5 bar): pressurised airbags pre-tension the frame; Table I only fixes k at 1.5 bar; 0.6-1.4 k_ref over 0-3 bar"}
  bending_saturation: {value: 0.6, source: assumed,
    reason: "mild tanh saturation theta = theta_max tanh(a u)/tanh(a): the slope falls by ~30 % over the range, as elastomer actuators stiffen near full pressure"}
  extension_saturation: {value: 0.6, source: assumed,
    reason: "the same mild tanh shape for the common-mode elongation"}
  gravity_m_per_s2: {value: 9.81, source: public, reason: "standard gravity"}
  gravity_direction: {value: [0.0, 0.0, -1.0], source: assumed,
    reason: "the arm stands upright on the PRA (arm base z up); configurable for hanging or side mounts"}
  residual_tol_Nm: {value: 1.0e-8, source: assumed,
    reason: "equilibrium residual |K(q - q_rest) + g - J^T f|_inf in N m or N; far below sensor resolution, reached in a few Newton steps"}
  newton_max_iterations: {value: 50, source: assumed, reason: "a cold start from the rest shape converges in < 10 steps; 50 flags a failure"}

pra:
  rotor_inertia_kg_m2: {value: 2.0e-3, source: assumed,
    reason: "vane rotor + slewing-bearing inner ring + arm mounting plate (~0.5 kg within r ~ 0.06 m); the arm's own inertia is added from its current shape"}
  dead_volume_cm3: {value: 8.0, source: assumed,
    reason: "per chamber: port, fittings and ~0.5 m of 4 mm hose to the valve"}
  polytropic_index: {value: 1.2, source: assumed,
    reason: "between isothermal (1.0) and adiabatic (1.4) for sub-second compression in small chambers"}
  fill_time_constant_s: {value: 0.04, source: assumed,
    reason: "valve-to-chamber flow (orifice + hose) time constant; chamber pressure relaxes to the valve output"}
  coulomb_friction_Nm: {value: 0.25, source: assumed,
    reason: "vane-seal sliding friction ~3 % of the 7.5 N m rating; the slewing bearing adds little"}
  breakaway_friction_Nm: {value: 0.40, source: assumed,
    reason: "static (breakaway) friction above Coulomb gives the stick-slip for small increments the paper cites in Sec. IV-A"}
  viscous_friction_Nm_s_per_rad: {value: 0.02, source: assumed, reason: "seal and bearing viscous drag"}
  stick_velocity_rad_per_s: {value: 1.0e-4, source: assumed,
    reason: "below this speed the rotor is treated as stuck (Karnopp friction model)"}
  atmospheric_pressure_kPa: {value: 101.325, source: public, reason: "standard atmosphere; the chambers hold gauge pressure"}

valves:
  time_constant_s: {value: 0.03, source: assumed,
    reason: "proportional pressure regulator step response ~ 0.1 s to 95 %"}
  arm_rate_limit_bar_per_s: {value: 20.0, source: assumed,
    reason: "flow-limited slew of a proportional valve into an airbag array; well above the controller's own command-rate limit"}
  pra_rate_limit_bar_per_s: {value: 20.0, source: assumed, reason: "the same valve type on the PRA chambers"}
  integration_rate_Hz: {value: 600.0, source: assumed,
    reason: "valves and PRA integrated at 600 Hz (10 steps per 60 Hz frame); resolves the PRA's ~10 Hz pneumatic-spring mode"}

mocap:
  frame_rate_Hz: {value: 60.0, source: paper, reason: "Sec. V: OptiTrack Prime 13 at 60 Hz"}
  position_noise_rms_mm: {value: 0.2, source: paper,
    reason: "Sec. V: measured static positional noise ~0.2 mm; taken as the RMS of the 3-D error (per-axis sigma = 0.2/sqrt(3))"}
  orientation_noise_rms_deg: {value: 0.1, source: assumed,
    reason: "0.2 mm marker noise over a ~0.1 m rigid body gives ~0.1 deg; RMS of the 3-D rotation vector"}
  rotor_orientation_noise_rms_deg: {value: 0.15, source: assumed,
    reason: "the rotor rigid body is smaller (~0.06 m marker spread), so its orientation is noisier"}
  latency_s: {value: 0.005, source: assumed, reason: "camera exposure, processing and streaming delay of a small optical system"}
  dropout_probability: {value: 0.0, source: assumed,
    reason: "off by default; fault-injection runs raise it to lose frames (NaN)"}

nominal:
  pra_stiffness_Nm_per_rad: {value: 3.183, source: assumed,
    reason: "nominal plant only: the static linear PRA map puts the full +/-0.45 MPa differential (7.5 N m) at the +/-135 deg stroke ends"}
