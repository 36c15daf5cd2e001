# Sparse actuation Jacobian J_a (Eq. 8) slopes per segment, for the equivalent inputs P = [Px, Py, Pz].
# Identified by experiments/fig5_identification.py (qpsoft.experiments.fig5_identification) on the
# simulated plant: independent inputs 0-100 % of 0-3 bar from the vertical configuration.
dtheta_x_dPx_deg_per_bar: {value: [19.7189, 18.7216, 15.2372, 24.1388], source: assumed,
  reason: "Fig. 5 protocol regressed on the simulated default plant (gravity, valves, mocap noise), seed 100: python experiments/fig5_identification.py --seed 100 --settle 2; slope of theta_x on Px; R2 [0.97848, 0.97705, 0.98218, 0.98211]"}
dtheta_y_dPy_deg_per_bar: {value: [19.9922, 17.9959, 14.9767, 23.5435], source: assumed,
  reason: "Fig. 5 protocol regressed on the simulated default plant (gravity, valves, mocap noise), seed 100: python experiments/fig5_identification.py --seed 100 --settle 2; slope of theta_y on Py; R2 [0.97687, 0.98144, 0.98362, 0.98468]"}
dd1_dPz_mm_per_bar: {value: [3.8136, 5.0358, 10.4938, 14.6963], source: assumed,
  reason: "Fig. 5 protocol regressed on the simulated default plant (gravity, valves, mocap noise), seed 100: python experiments/fig5_identification.py --seed 100 --settle 2; slope of d1 = d2 on Pz (symmetric PSP split); R2 [0.99794, 0.9982, 0.99815, 0.99821]"}
dd2_dPz_mm_per_bar: {value: [3.8136, 5.0358, 10.4938, 14.6963], source: assumed,
  reason: "Fig. 5 protocol regressed on the simulated default plant (gravity, valves, mocap noise), seed 100: python experiments/fig5_identification.py --seed 100 --settle 2; slope of d2 = d1 on Pz (symmetric PSP split); R2 [0.99794, 0.9982, 0.99815, 0.99821]"}
