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
  axial_stiffness_N_per_mm: {value: [75.92, 45.91, 17.28, 11.52], source: assumed,
    reason: "derived from Table I with the assumed airbag area: full common pressure (4 chambers x 3 bar x pi s^2/4 = F_ref) stretches each segment by its Table I elongation ratio eps through the hardening law, k = F_ref tanh(a_e)/(a_e eps L)"}
  stiffness_pressure_gain: {value: 0.4, source: assumed,
    reason: "bending and torsional k(p_mean) = k_ref (1 + c (p_mean - 1.5 bar)/1.5 bar): pressurised airbags pre-tension the frame; Table I only fixes k at 1.5 bar; 0.6-1.4 k_ref over 0-3 bar. The axial stiffness stays: the airbags' push is the axial load itself"}
  bending_saturation: {value: 0.6, source: assumed,
    reason: "honeycomb hardening a in theta = (M_ref/k) tanh(a M/M_ref)/a: small-moment stiffness is Table I, the secant stiffness rises ~10 % at one full chamber as the TPU cell walls straighten"}
  extension_saturation: {value: 0.6, source: assumed,
    reason: "the same hardening a_e of the cells in extension, eps = (F_ref/(k L)) tanh(a_e F/F_ref)/a_e"}
  gravity_m_per_s2: {value: 9.81, source: public, reason: "standard gravity"}
  gravity_direction: {value: [0.0, 0.0, -1.0], source: assumed,
    reason: "the arm stands upright on the PRA (arm base z up); configurable for hanging or side mounts"}
  residual_tol_Nm: {value: 1.0e-8, source: assumed,
    reason: "equilibrium residual |K(q - q_rest) + g - J^T f|_inf in N m or N; far below sensor resolution, reached in a few Newton steps"}
  newton_max_iterations: {value: 50, source: assumed, reason: "a cold start from the rest shape converges in < 10 steps; 50 flags a failure"}

chambers:
  lever_arm_mm: {value: [26.0, 23.0, 20.0, 19.5], source: assumed,
    reason: "airbag centre on the segment axis side of the honeycomb: half the Table I airbag size plus one Table I wall thickness (22.5+3.5, 20+3, 17.5+2.5, 17.5+2)"}
  airbag_volume_fraction: {value: 0.4, source: assumed,
    reason: "vented airbag array volume / (pi s^2/4 x segment length): the flat mesh airbags fill ~40 % of their column, the rest is honeycomb walls and end caps"}
  airbag_compliance: {value: 0.3, source: assumed,
    reason: "nylon-mesh-reinforced airbags swell ~30 % in volume from vented to 3 bar before the mesh locks"}
  tube_volume_cm3: {value: 12.6, source: assumed,
    reason: "1 m of 4 mm inner-diameter hose from the valve manifold to the airbag, plus fittings"}
  sonic_conductance_l_per_s_bar: {value: 0.4, source: assumed,
    reason: "ISO 6358 C of a small proportional pressure regulator outlet in series with 1 m of 4 mm hose (each ~0.6-1 l/(s bar))"}
  critical_ratio: {value: 0.3, source: assumed,
    reason: "ISO 6358 b typical of valve + hose flow paths (an ideal nozzle is 0.528; hose friction lowers it)"}
  polytropic_index: {value: 1.2, source: assumed,
    reason: "between isothermal (1.0) and adiabatic (1.4) for sub-second fills of ~0.1 l chambers"}
  temperature_K: {value: 293.15, source: assumed, reason: "supply air at room temperature"}

honeycomb:
  helix_angle_deg: {value: 0.5, source: assumed,
    reason: "printed TPU cells lean slightly along the print path, so extension twists the segment (tan beta dL/r, ~1-2 deg per segment at full pressure); not measured in the paper"}
  bend_twist_coupling_rad_per_rad2: {value: 0.05, source: assumed,
    reason: "helical cells also twist under bending, even in the bending direction: 0.05 rad/rad^2 gives ~1.8 deg at the 45 deg Table I bend of segment 1"}
  robot_seed: {value: 0, source: assumed,
    reason: "which simulated unit is built (fabrication scatter below); separate from the noise generator so a robot stays the same across runs"}
  azimuth_scatter_deg: {value: 2.0, source: assumed,
    reason: "sigma of each airbag array's azimuth about its nominal 0/90/180/270 deg: hand-inserted airbags in a printed frame sit within a few degrees"}
  area_scatter: {value: 0.04, source: assumed,
    reason: "relative sigma of each airbag's effective area: hand-sealed mesh airbags differ by a few percent"}
  stiffness_scatter: {value: 0.03, source: assumed,
    reason: "relative sigma of each segment's bending, torsion and axial stiffness: print-to-print TPU wall variation"}
  helix_scatter_deg: {value: 0.3, source: assumed, reason: "sigma of the per-segment cell lean"}
  play_bending_deg: {value: 0.3, source: assumed,
    reason: "half-width of the TPU hysteresis (play operator) on bending and twist: a loop a few percent of the bending range wide, as elastomer actuators show"}
  play_elongation_mm: {value: 0.2, source: assumed, reason: "the same hysteresis on each segment's extension"}
  creep_ratio: {value: 0.03, source: assumed,
    reason: "TPU creep: after a long hold the rest deformation grows ~3 % beyond the elastic one"}
  creep_time_constant_s: {value: 20.0, source: assumed,
    reason: "first-order creep of TPU under sustained load over tens of seconds"}

pra:
  rotor_inertia_kg_m2: {value: 2.0e-3, source: assumed,
    reason: "vane rotor + slewing-bearing inner ring + arm mounting plate (~0.5 kg within r ~ 0.06 m); the arm's own inertia is added from its current shape. No public DRVS-32 rotor inertia was found; the public size-32 vane-drive weight (Festo DSR-32-P, 1285 g, mostly the die-cast zinc housing) puts the polymer vane and steel shaft well below the plate's share"}
  dead_volume_cm3: {value: 8.0, source: assumed,
    reason: "per chamber: port, fittings and ~0.5 m of 4 mm hose to the valve; no public DRVS-32 dead-volume figure was found"}
  polytropic_index: {value: 1.2, source: assumed,
    reason: "between isothermal (1.0) and adiabatic (1.4) for sub-second compression in small chambers"}
  fill_time_constant_s: {value: 0.04, source: assumed,
    reason: "valve-to-chamber flow (orifice + hose) time constant; chamber pressure relaxes to the valve output"}
  coulomb_friction_Nm: {value: 0.25, source: assumed,
    reason: "vane-seal sliding friction ~3 % of the 7.5 N m rating; the slewing bearing adds little. No public DRVS-32 friction figure was found; Festo vane drives list a minimum operating pressure (1.8 bar for the DSM family), a bound for reliable swivelling under rated load, not a friction measurement"}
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
