# Sparse actuation Jacobian J_a (Eq. 8) slopes per segment, for the equivalent inputs P = [Px, Py, Pz].
# Identified by experiments/fig5_identification.py (qpsoft.experiments.fig5_identification) on the
# simulated plant: independent inputs 0-100 % of 0-3 bar from the vertical configuration.
dtheta_x_dPx_deg_per_bar: {value: [19.7184, 18.7304, 15.2427, 24.1478], source: assumed,
  reason: "Fig. 5 protocol regressed on the simulated default plant (gravity, valves, mocap noise), seed 0: python experiments/fig5_identification.py --seed 0 --settle 2; slope of theta_x on Px; R2 [0.97853, 0.97707, 0.98202, 0.9821]"}
dtheta_y_dPy_deg_per_bar: {value: [19.9966, 17.9876, 14.9796, 23.5408], source: assumed,
  reason: "Fig. 5 protocol regressed on the simulated default plant (gravity, valves, mocap noise), seed 0: python experiments/fig5_identification.py --seed 0 --settle 2; slope of theta_y on Py; R2 [0.97678, 0.98142, 0.98363, 0.98464]"}
dd1_dPz_mm_per_bar: {value: [3.7994, 5.0418, 10.4918, 14.6958], source: assumed,
  reason: "Fig. 5 protocol regressed on the simulated default plant (gravity, valves, mocap noise), seed 0: python experiments/fig5_identification.py --seed 0 --settle 2; slope of d1 = d2 on Pz (symmetric PSP split); R2 [0.99813, 0.99813, 0.99812, 0.99819]"}
dd2_dPz_mm_per_bar: {value: [3.7994, 5.0418, 10.4918, 14.6958], source: assumed,
  reason: "Fig. 5 protocol regressed on the simulated default plant (gravity, valves, mocap noise), seed 0: python experiments/fig5_identification.py --seed 0 --settle 2; slope of d2 = d1 on Pz (symmetric PSP split); R2 [0.99813, 0.99813, 0.99812, 0.99819]"}
