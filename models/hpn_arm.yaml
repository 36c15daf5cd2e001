# System S: 4-segment honeycomb pneumatic network (HPN) arm on a pneumatic rotary actuator (PRA).
# Every number is tagged: paper (seed 000), public (data sheets), assumed (our choice, with a reason).
# Units are in the key names; qpsoft converts to SI on load.
name: hpn_arm
actuation_jacobian_file: hpn_actuation_jacobian.yaml

segments:
  count: {value: 4, source: paper, reason: "Sec. II-B: four-segment HPN arm"}
  length_cm: {value: [15, 14, 13, 13], source: paper, reason: "Table I, undeformed length"}
  elongation_ratio_pct: {value: [15, 21, 46, 69], source: paper, reason: "Table I, elongation ratio"}
  max_bending_deg: {value: [45, 55, 57, 70], source: paper, reason: "Table I, max bending angle"}
  bending_stiffness_Nm_per_deg: {value: [0.260, 0.190, 0.145, 0.085], source: paper,
    reason: "Table I, bending stiffness with all airbags at 1.5 bar"}
  torsional_stiffness_Nm_per_deg: {value: [3.17, 1.96, 1.09, 0.63], source: paper,
    reason: "Table I, torsional stiffness with all airbags at 1.5 bar"}
  wall_thickness_mm: {value: [3.5, 3.0, 2.5, 2.0], source: paper, reason: "Table I, honeycomb wall thickness"}
  airbag_size_mm: {value: [45, 40, 35, 35], source: paper, reason: "Table I, airbag size"}
  d1_fraction: {value: 0.5, source: assumed,
    reason: "prismatic-spherical-prismatic model: the spherical joint sits at mid-segment (symmetric arc approximation)"}

chambers:
  azimuth_deg: {value: [0, 90, 180, 270], source: paper,
    reason: "Sec. II-B: four parallel airbag arrays per segment; 90 deg apart"}
  p_min_bar: {value: 0.0, source: paper, reason: "Fig. 5: calibrated range 0-3 bar"}
  p_max_bar: {value: 3.0, source: paper, reason: "Fig. 5: calibrated range 0-3 bar (airbags rated 0.35 MPa)"}
  p_rate_max_bar_per_s: {value: 3.0, source: assumed,
    reason: "commanded chamber-pressure rate limit: full range in 1 s, well inside a proportional valve's slew"}
  stiffness_reference_bar: {value: 1.5, source: paper, reason: "Table I footnote b: stiffness measured at 1.5 bar"}

pra:
  model: "Festo DRVS-32-270-P"
  stroke_deg: {value: [-135.0, 135.0], source: assumed,
    reason: "the paper gives a 270 deg stroke, not its zero; zero at mid-stroke so the initial pose can roll both ways"}
  torque_Nm: {value: 7.5, source: paper, reason: "Sec. II-B: nominal torque 7.5 N m at 0.45 MPa"}
  torque_pressure_MPa: {value: 0.45, source: paper, reason: "Sec. II-B: nominal torque 7.5 N m at 0.45 MPa"}
  p_min_MPa: {value: 0.0, source: assumed, reason: "chambers vent to atmosphere (gauge 0)"}
  p_max_MPa: {value: 0.45, source: paper,
    reason: "the paper's rated operating pressure for the 7.5 N m figure; used as the supply limit"}
  bias_MPa: {value: 0.225, source: assumed,
    reason: "bias p_b at mid-range gives the symmetric allocation of Eq. (14) its full +/-0.45 MPa authority"}

initial_pose:
  user_pose_mm_deg: {value: [0, 450, 300, -90, 0, 0], source: paper,
    reason: "Sec. V-A: every Table II target is approached from this pose"}

control:
  period_s: {value: 0.1, source: paper, reason: "Sec. V: controller updated at 10 Hz"}
