# Sparse actuation Jacobian J_a (Eq. 8) slopes per segment, for the equivalent inputs P = [Px, Py, Pz].
# PLACEHOLDERS derived from Table I until the Fig. 5 identification (experiments/fig5_identification.py)
# regresses them on the plant and rewrites this file.
dtheta_x_dPx_deg_per_bar: {value: [15.0, 18.333, 19.0, 23.333], source: assumed,
  reason: "placeholder: Table I max bending over the full 3 bar differential range"}
dtheta_y_dPy_deg_per_bar: {value: [15.0, 18.333, 19.0, 23.333], source: assumed,
  reason: "placeholder: Table I max bending over the full 3 bar differential range"}
dd1_dPz_mm_per_bar: {value: [3.75, 4.9, 9.967, 14.95], source: assumed,
  reason: "placeholder: half of Table I elongation over the full 3 bar common range"}
dd2_dPz_mm_per_bar: {value: [3.75, 4.9, 9.967, 14.95], source: assumed,
  reason: "placeholder: half of Table I elongation over the full 3 bar common range"}
