# Sparse actuation Jacobian J_a (Eq. 8) slopes per segment, for the equivalent inputs P = [Px, Py, Pz].
# Identified by experiments/fig5_identification.py (qpsoft.experiments.fig5_identification) on the
# simulated plant: independent inputs 0-100 % of 0-3 bar from the vertical configuration.
dtheta_x_dPx_deg_per_bar: {value: [16.7421, 19.7881, 19.8952, 23.8403], source: assumed,
  reason: "Fig. 5 protocol regressed on the simulated default plant (gravity, valves, mocap noise), seed 0: python experiments/fig5_identification.py --seed 0 --settle 2; slope of theta_x on Px; R2 [0.9957, 0.99612, 0.99697, 0.99755]"}
dtheta_y_dPy_deg_per_bar: {value: [16.747, 19.7825, 19.8958, 23.8359], source: assumed,
  reason: "Fig. 5 protocol regressed on the simulated default plant (gravity, valves, mocap noise), seed 0: python experiments/fig5_identification.py --seed 0 --settle 2; slope of theta_y on Py; R2 [0.99561, 0.99611, 0.997, 0.99753]"}
dd1_dPz_mm_per_bar: {value: [3.8253, 4.9785, 10.0563, 15.0678], source: assumed,
  reason: "Fig. 5 protocol regressed on the simulated default plant (gravity, valves, mocap noise), seed 0: python experiments/fig5_identification.py --seed 0 --settle 2; slope of d1 = d2 on Pz (symmetric PSP split); R2 [0.99735, 0.9976, 0.99764, 0.99772]"}
dd2_dPz_mm_per_bar: {value: [3.8253, 4.9785, 10.0563, 15.0678], source: assumed,
  reason: "Fig. 5 protocol regressed on the simulated default plant (gravity, valves, mocap noise), seed 0: python experiments/fig5_identification.py --seed 0 --settle 2; slope of d2 = d1 on Pz (symmetric PSP split); R2 [0.99735, 0.9976, 0.99764, 0.99772]"}
