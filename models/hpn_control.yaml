# System S controller settings (seed 000, Sec. IV). Shared by all four Table II presets.
# The paper gives the structure (Alg. 1, Eq. 9-14) and k_min; it does not publish gains, step sizes or
# thresholds, so those are ours (assumed), chosen on the nominal plant and kept fixed for every preset.
name: hpn_control

period_s: {value: 0.1, source: paper, reason: "Sec. V: controller updated at 10 Hz"}

estimation:
  step_size: {value: 1.0, source: assumed, reason: "full Gauss-Newton step; the paper-faithful preset overrides it with a small step"}
  tol_pos_mm: {value: 0.001, source: assumed, reason: "1 um: far below the 0.2 mm mocap noise, so estimation never limits accuracy"}
  tol_rot_deg: {value: 0.0005, source: assumed, reason: "same relative size as the position tolerance"}
  max_iters: {value: 60, source: assumed, reason: "cap for a cold start from the vertical q0; Gauss-Newton needs < 15"}
  damping: {value: 1.0e-6, source: assumed, reason: "Tikhonov term of the pseudoinverse, only active near rank loss"}

global_ik:
  step_size: {value: 1.0, source: assumed, reason: "full step with backtracking; the paper-faithful preset uses a small step"}
  tol_pos_mm: {value: 0.001, source: assumed, reason: "IK residual threshold well below the 0.05 mm nominal-plant target"}
  tol_rot_deg: {value: 0.0005, source: assumed, reason: "IK residual threshold well below the 0.01 deg nominal-plant target"}
  max_iters: {value: 60, source: assumed, reason: "cap per control cycle (reinitialised from q_n every cycle)"}
  damping: {value: 1.0e-6, source: assumed, reason: "Tikhonov term of the pseudoinverse"}
  rotation_weight_m_per_rad: {value: 0.1, source: assumed,
    reason: "task weight of orientation residuals in the bounded QP/NLP: 1 rad counts as 0.1 m (arm scale)"}
  regularization: {value: 1.0e-6, source: assumed, reason: "step regularisation in the bounded QP"}

paper:
  # The paper algorithm's small-step iterations (Sec. IV-A.1, IV-B.1: alpha << 1 "until the residual
  # threshold is met"). The thresholds are the ones above; only alpha and the iteration budget differ.
  estimation:
    step_size: {value: 0.1, source: assumed, reason: "the paper's alpha << 1 is unpublished; 0.1 reduces the residual by ~10 % per iteration"}
    max_iters: {value: 1500, source: assumed,
      reason: "budget that converges with the metric below (lengths in mm): from q0, alpha = 0.1 needs a median 310 and at most 392 iterations to 1 um over 40 random feasible configurations (118 at s = 1 m); at the earlier 400, 9 of 16 tuning-seed-100 trials (4 targets x 4 presets) had cycles ending up to 16.7 mm short, at 1500 none (worst 0.001 mm, failures unchanged, 2x the wall time); a cycle that still ends above the threshold reports its residual"}
  global_ik:
    step_size: {value: 0.1, source: assumed, reason: "the paper's alpha << 1, the same as estimation"}
    max_iters: {value: 1500, source: assumed,
      reason: "the same budget as estimation (the same small step and metric); global IK restarts from q_n every cycle and reports its final residual"}
  # The metric of the paper algorithm's pseudoinverses (estimation, Eq. 9 global IK, the PBKS steps and phase
  # correction, Eq. 11): J+ = W J^T (J W J^T + lambda I)^-1 with W = s^2 on every d1, d2 and 1 on the angles,
  # the minimum-norm step with d expressed in units of s. The paper does not state the units of q; at s = 1 m
  # 1 m of elongation weighs like 1 rad of bending, so a 10 mm tip error costs 0.01 as elongation, ~0.1 as bending.
  pinv_length_scale_m: {value: 0.001, source: assumed, reason: "chosen by experiments/tune_system_s.py --algorithm paper --start pinv_length_scale=0.001 --only pra_kp pra_ki pra_kd arm_ki arm_kp pinv_length_scale on tuning seed 100 (coordinate search with every preset of the paper algorithm scored, its targets never evaluated); shared by all presets"}
  # The paper algorithm's own PID gains (Eq. 11 arm, Eq. 13 PRA; unpublished) and the metric above, the same for all
  # four presets as in the paper, chosen on tuning seed 100 (4 targets x 4 presets, 20 s each) in two coordinate
  # searches of tune_system_s.py --algorithm paper. From the earlier gains at s = 1 m (--only pinv_length_scale arm_ki
  # arm_kp arm_kd, 11 candidates): s = 1 m kept, 15/16 failures at s = 1 m and at 1 mm alike (steady 171 vs 61 mm),
  # the tie going to the one earlier success at 1 m. From s = 1 mm (--start pinv_length_scale=0.001 --only pra_kp
  # pra_ki pra_kd arm_ki arm_kp pinv_length_scale, 16 candidates): 13/16 failures, steady 21 mm (s = 10 mm: 13/16,
  # 16 mm, later inside 5 mm/2 deg; s = 1 m with these gains: 16/16, 200 mm). At s = 1 m the pseudoinverses put
  # position errors into elongation and every chamber of some segments runs to p_min or p_max (no bending authority,
  # steps clipped whole); at 1 mm the pressures stay inside their range, and in the trial looked at (full, target 0)
  # what remains is PRA stick-slip hunting of +-8 deg around theta_d (no stiction aid in the paper algorithm).
  # The qpsoft gains below (arm, pra) were tuned for the bounded steps of the qpsoft algorithm and are not used by it.
  arm:
    kp: {value: [0, 0, 0, 0, 0, 0], source: assumed, reason: "chosen by experiments/tune_system_s.py --algorithm paper --start pinv_length_scale=0.001 --only pra_kp pra_ki pra_kd arm_ki arm_kp pinv_length_scale on tuning seed 100 (coordinate search with every preset of the paper algorithm scored, its targets never evaluated); shared by all presets"}
    ki: {value: [0.35, 0.35, 0.35, 0.35, 0.35, 0.35], source: assumed, reason: "chosen by experiments/tune_system_s.py --algorithm paper --start pinv_length_scale=0.001 --only pra_kp pra_ki pra_kd arm_ki arm_kp pinv_length_scale on tuning seed 100 (coordinate search with every preset of the paper algorithm scored, its targets never evaluated); shared by all presets"}
    kd: {value: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1], source: assumed, reason: "chosen by experiments/tune_system_s.py --algorithm paper --start pinv_length_scale=0.001 --only pra_kp pra_ki pra_kd arm_ki arm_kp pinv_length_scale on tuning seed 100 (coordinate search with every preset of the paper algorithm scored, its targets never evaluated); shared by all presets"}
  pra:
    kp: {value: 0.05, source: assumed, reason: "chosen by experiments/tune_system_s.py --algorithm paper --start pinv_length_scale=0.001 --only pra_kp pra_ki pra_kd arm_ki arm_kp pinv_length_scale on tuning seed 100 (coordinate search with every preset of the paper algorithm scored, its targets never evaluated); shared by all presets"}
    ki: {value: 0.01, source: assumed, reason: "chosen by experiments/tune_system_s.py --algorithm paper --start pinv_length_scale=0.001 --only pra_kp pra_ki pra_kd arm_ki arm_kp pinv_length_scale on tuning seed 100 (coordinate search with every preset of the paper algorithm scored, its targets never evaluated); shared by all presets"}
    kd: {value: 0.1, source: assumed, reason: "chosen by experiments/tune_system_s.py --algorithm paper --start pinv_length_scale=0.001 --only pra_kp pra_ki pra_kd arm_ki arm_kp pinv_length_scale on tuning seed 100 (coordinate search with every preset of the paper algorithm scored, its targets never evaluated); shared by all presets"}

pbks:
  k_min: {value: 0.03, source: paper, reason: "Alg. 1 parameter"}
  eps_phi_deg: {value: 0.5, source: assumed, reason: "below this remaining phase distance PBKS treats the arm as synchronised"}
  eps_theta_deg: {value: 0.5, source: assumed, reason: "below this remaining PRA distance PBKS treats the PRA as synchronised"}
  step_size: {value: 0.1, source: assumed, reason: "small pseudoinverse step of the real-time phase projection (Sec. IV-A.2)"}
  max_iters: {value: 200, source: assumed, reason: "cap of the real-time phase projection per cycle"}
  rho_min_mm: {value: 30.0, source: assumed,
    reason: "below this arm-projection radius the phase is ill-defined; PBKS then releases the phase constraint"}
  progress_margin: {value: 0.01, source: assumed, reason: "tuned: 0.01, the roll tuning s choice on tuning seed 100 with every trial starting from the TPU memory its settle left: experiments/tune_system_s.py --roll --only pbks_progress_margin pra_handoff_arrival pra_handoff_bending pra_handoff_resume (from the file values 0.02 / 0 / 1 / 1, its targets never evaluated) scored margins 0 / 0.01 / 0.02 / 0.05 at 0 / 0 / 0 / 0 full and 7 / 5 / 7 / 5 all-preset Table II failures on 3 targets, Fig. 8 overshoot of full 42.8 / 7.0 / 9.6 / 16.7 mm and of torsion_free 46.8 / 9.2 / 17.6 / 38.5 mm; the hand-off settings unchanged. Before that protocol change the tuning chose 0.02 (record below; seed-100 Fig. 8 overshoot of full 10.5 mm at 0.02, 8.07 mm at 0.01, 45.0 mm at 0). Fig. 10 does not argue against it: with the release of a rotor that falls behind its reference (see stall_timeout_cycles) the full framework s blocked torque at beta = 90 deg (30 deg at 6 deg/s against the locked end, read at 8 s) is, margin 0 / 0.01 / 0.02, 7.49 / 7.23 / 7.84 N m on the smoke-test start (tests/test_experiments_s.py) and 5.52 / 5.41 / 5.52 N m on the tuning seed 100 start (without that release 2.40 and 3.30 N m at 0.01: the locked rotor creeps about 5 deg in 8 s, above eps_theta per stall window, so the stillness release alone never fired). Tuning record (this code): experiments/tune_system_s.py --roll --only pbks_progress_margin pra_handoff_arrival pra_handoff_bending pra_handoff_resume on tuning seed 100 (from the file values 0 / 0 / 1 / 1, its targets never evaluated): margins 0 / 0.01 / 0.02 / 0.05 scored 2 / 1 / 0 / 0 full and 8 / 7 / 6 / 6 all-preset Table II failures on 3 targets, Fig. 8 overshoot of full 44.0 / 8.1 / 10.5 / 17.8 mm and of torsion_free 50.5 / 6.5 / 9.2 / 16.1 mm; chosen 0.02 (hand-off settings unchanged). Seed-100 Table II (30 targets) failures at 5 mm/2 deg / 2 mm/1 deg, margin 0 / 0.01 / 0.02: full 2/3, 0/2, 0/0; no_pbks 0/0 all; torsion_free 2/2, 1/4, 1/1; incremental 26/30 all. Earlier tuning record: chosen on tuning seed 100 by experiments/tune_system_s.py --roll --only pbks_progress_margin pra_handoff_arrival pra_handoff_bending pra_handoff_resume (coordinate search from the file values 0 / 0 / 1 / 1, its targets never evaluated; Table II failures of full at 5 mm/2 deg plus 2 mm/1 deg on 3 targets scored first, then all four presets, then Fig. 9 and the Fig. 8 overshoot of full and torsion_free): with the hand-off bending on, margins 0 / 0.01 / 0.02 / 0.05 scored 2 / 0 / 2 / 0 full and 8 / 6 / 8 / 6 all-preset failures, with a Fig. 8 overshoot of full 44.0 / 8.1 / 10.5 / 17.8 mm and of torsion_free 50.5 / 6.5 / 9.2 / 16.1 mm (the earlier search without the hand-off bending rejected 0.01: a full target left near 1 mm / 1.4 deg at 30 s, the handed-off roll closing at a few hundredths of a degree per second). Re-run on the merged code (with the moving-goal lead): margins 0 / 0.01 / 0.02 / 0.05 scored 0 / 0 / 0 / 0 full and 7 / 5 / 7 / 5 all-preset failures, Fig. 8 overshoot of full 42.8 / 7.0 / 9.6 / 16.7 mm and of torsion_free 46.8 / 9.2 / 17.6 / 38.5 mm (measured with every trial starting from the TPU memory its settle left, a protocol change that is not merged). Measured as the default before that (seed 100): Table II (30 targets) failures at 5 mm/2 deg / 2 mm/1 deg full 1/3 -> 0/0, no_pbks 0/0 -> 0/0, torsion_free 2/4 -> 1/2, incremental 24/28 -> 26/30 (all presets 62 -> 59); Fig. 8 (2 trials) overshoot of full 37.9 -> 8.1 mm, torsion_free 44.5 -> 6.5 mm. Beyond Alg. 1 (qpsoft algorithm only, the paper algorithm runs without it; 0: off): both references are paced by the rotor measured share s of its move, the arm phase reference at most s plus this margin, the PRA reference at least s plus it (qpsoft.control.pbks.PBKS.bound_progress); an arm measured past the bound is held where it is, not sent back; no bound while a time-indexed reference moves the goal; shared by all presets"}
  stall_timeout_cycles: {value: 20, source: assumed,
    reason: "assumed. A rotor that has not moved by more than eps_theta for this many cycles (2 s), judged across goals, counts as blocked, and so does one whose tracking error |theta_d - theta_n| to the reference its PID followed is above eps_theta and has not shrunk by more than eps_theta over this many cycles (a rotor held by an external constraint that still creeps, Fig. 10's locked end; no threshold of its own): both references then advance with Alg. 1 again (k_min), so the bound cannot deadlock"}

arm:
  kp: {value: [0.2, 0.2, 0.2, 0.2, 0.2, 0.2], source: assumed, reason: "chosen by experiments/tune_system_s.py on tuning seed 100 (coordinate search, its targets never evaluated); shared by all presets"}
  ki: {value: [0.35, 0.35, 0.35, 0.35, 0.35, 0.35], source: assumed, reason: "chosen by experiments/tune_system_s.py on tuning seed 100 (coordinate search, its targets never evaluated); shared by all presets"}
  kd: {value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0], source: assumed, reason: "no derivative action: mocap noise would be amplified"}
  max_step_mm: {value: 40.0, source: assumed, reason: "per-cycle task-space step limit of the arm loop (keeps steps inside the linear range)"}
  max_step_deg: {value: 8.0, source: assumed, reason: "per-cycle orientation step limit of the arm loop"}
  rate_feedforward: {value: 0.25, source: assumed, reason: "chosen by experiments/tune_system_s.py --roll on tuning seed 100 (coordinate search, its targets never evaluated); shared by all presets"}

pra:
  kp: {value: 0.02, source: assumed, reason: "chosen by experiments/tune_system_s.py on tuning seed 100 (coordinate search, its targets never evaluated); shared by all presets"}
  ki: {value: 0.01, source: assumed, reason: "chosen by experiments/tune_system_s.py on tuning seed 100 (coordinate search, its targets never evaluated); shared by all presets"}
  kd: {value: 0.1, source: assumed, reason: "chosen by experiments/tune_system_s.py on tuning seed 100 (coordinate search, its targets never evaluated); shared by all presets"}
  friction_feedforward_Nm: {value: 0.2, source: assumed,
    reason: "beyond the paper: the controller's estimate of the vane seal's Coulomb friction (below a typical ~0.25 N m, ~3 % of the 7.5 N m rating, so it never drives the rotor on its own), added in the direction of the angle error so a small correction is not lost in stiction"}
  friction_band_deg: {value: 0.5, source: assumed,
    reason: "the feed-forward fades in as tanh(error / band): ~3x the angle noise, so noise alone cannot break the rotor free"}
  handoff_deg: {value: 4.0, source: assumed,
    reason: "beyond the paper: when global IK asks the PRA for less than this, the PRA holds and IK re-solves with theta_rot fixed, so the arm takes the remainder instead of the PRA stick-slipping (Sec. IV-A.1 names the problem)"}
  handoff_arrival_deg: {value: 0, source: assumed, reason: "tuned: off (0), chosen with the progress margin on tuning seed 100 by experiments/tune_system_s.py --roll --only pbks_progress_margin pra_handoff_arrival pra_handoff_bending pra_handoff_resume (coordinate search, its targets never evaluated): at margin 0.01 with the hand-off bending, 0 / 2 / 3 deg scored 0 / 0 / 0 full and 6 / 8 / 6 all-preset Table II failures on 3 targets, Fig. 8 the same (the tie to the first). Beyond the paper (0: off): no hand-off until a new goal rotor has first come this close to the goal PRA angle, so a rotor that sticks a few degrees short during a large move finishes it instead of handing the remaining roll to the arm; applies only to a move whose first increment is at least the hand-off threshold; shared by all presets"}
  handoff_rate_deg_s: {value: 0, source: assumed, reason: "off (0): measured on tuning seed 100 (Table II target 1 of 3, full, margin 0.01, before the hand-off bending): 0.01 and 0.1 deg/s hand a 1.3-3.9 deg remainder back to the PRA, which stick-slips 3-6 deg past it and hunts (2.6 mm / 2.5 deg and 8.4 mm / 3.3 deg left at 30 s, against 1.8 mm / 2.7 deg with it off); kept as an option, in the roll tuning grid. Beyond the paper (0: off): the least roll remainder the arm must close per second of a hand-off; every handoff_window_s the free global IK PRA increment is measured again, and if the arm closed less than this rate times the window while more than that is left, the remainder goes back to the PRA (no new hand-off until the rotor has taken half of it); shared by all presets"}
  handoff_window_s: {value: 2.0, source: assumed,
    reason: "the hand-off progress window: 20 cycles at 10 Hz, long against the angle noise (a remainder re-measured every cycle would count noise as progress) and short against the 30 s regulation"}
  handoff_bending: {value: 1, source: assumed, reason: "kept on (1) by experiments/tune_system_s.py --roll --only pbks_progress_margin pra_handoff_arrival pra_handoff_bending pra_handoff_resume on tuning seed 100: at margin 0.01, 0 / 1 scored 2 / 0 full and 10 / 6 all-preset Table II failures on 3 targets. Traced on seed 100 (Table II target 1 of 3, full, margin 0.01): the held IK converges, PBKS is at the goal phase with k = 1, no step limit, and the measured error falls from 3.7 deg at 0.05 deg/s; with 1 the target ends at 0.7 mm / 0.1 deg. Beyond the paper (0/1): 1: while the PRA is held for a hand-off, the arm task step of Eq. 11 goes through the actuated coordinates only (the torsion columns of J_c zeroed, as in the global IK J tilde of Eq. 9 that planned the held goal), so the arm bends the handed-off roll as the held IK planned it; 0: the torsion-aware J_c pseudoinverse gives most of the roll error to the torsion coordinates, which no pressure moves (Eq. 12); shared by all presets"}
  handoff_resume_after_motion: {value: 1, source: assumed, reason: "on (1): no Table II, Fig. 8 or Fig. 9 motion measure of the roll tuning sees it (a tie, kept); with the progress margin 0.01 the 24 deg roll sweep of the smoke tests (seed-0 start, 6 deg/s, 8 s hold) ends 10.6 mm off with 0 (the rotor stick-slips to rest 2 deg off theta_d = 18 deg and stays, the tool off by that angle times its radius, PBKS at the goal phase) and 1.3 mm with 1. Beyond the paper (0/1): 1: the hand-off, suspended while a time-indexed reference moves the goal, resumes once the goal pose has held still for handoff_window_s (the reference hold); 0: suspended until the next new goal; shared by all presets"}
  slip_release_threshold_deg: {value: 0.5, source: assumed,
    reason: "beyond the paper: a cycle-to-cycle rotor motion above this (~3x the angle noise) toward the reference means it broke free; if at that pace it reaches the reference within the look-ahead below, the torque built up against stiction is dropped so it does not overshoot"}
  slip_release_lookahead_cycles: {value: 3.0, source: assumed,
    reason: "release only when the remaining error is under 3 cycles of the current motion: a breakaway about to overshoot, not a rotor winding up a held load (locked end) with its error still large"}
  slip_release_arrival_deg: {value: 0, source: assumed, reason: "off, chosen by experiments/tune_system_s.py --roll --only pra_slip_arrival pra_kick pra_kick_once_per_goal on tuning seed 100, which scores Table II failures at 5 mm/2 deg plus 2 mm/1 deg first: 0 scored 5, 1-10 deg scored 6; at 2 deg the seed-100 Fig. 8 full overshoot falls from 38.1 to 5.1 mm (the slip release otherwise drops the torque at every breakaway of the move, since PBKS keeps theta_d only 1-5 deg ahead of the rotor, and the rotor sticks again) but full target 2 of the 3-target seed-100 Table II ends at 1.98 mm / 1.78 deg; kept as an option"}
  rate_feedforward_Nm: {value: 0.3, source: assumed, reason: "chosen by experiments/tune_system_s.py --roll on tuning seed 100 (coordinate search, its targets never evaluated); shared by all presets"}
  rate_band_deg_s: {value: 1.0, source: assumed,
    reason: "the rate feed-forward fades in as tanh(goal rate / band): a 3 deg/s roll gets it in full, a goal that stops loses it"}
  rate_smoothing_cycles: {value: 10.0, source: assumed,
    reason: "low-pass of the goal's PRA rate over 1 s: the per-cycle IK goal jitters by the angle noise"}
  moving_goal_lead: {value: 0.55, source: assumed, reason: "beyond the paper (0: off; qpsoft algorithm only, with the rate feed-forward): while a time-indexed goal moves, the rotor is sent toward theta_d + lead (theta_g - theta_d), taking a share of PBKS's lag behind the goal's PRA angle so that the lag and the off-path intermediate arm reference decay; it fades with the goal's motion like the rate feed-forward, no effect on a fixed goal. Chosen by experiments/tune_system_s.py --goal-lead --roll-trials 3 on tuning seed 100 (worst of 3 noise seeds of the Fig. 9 roll and of the grid neighbours, its targets never evaluated); worst seed's mean position / non-roll error per lead: 0: 5.00 mm / 0.84 deg; 0.25: 5.28 mm / 0.34 deg; 0.4: 5.27 mm / 0.45 deg; 0.45: 5.55 mm / 0.62 deg; 0.5: 3.28 mm / 0.33 deg; 0.55: 3.69 mm / 0.38 deg; 0.6: 4.16 mm / 0.45 deg; 0.65: 4.31 mm / 0.46 deg; 0.75: 13.02 mm / 1.68 deg"}
  breakaway_kick_Nm: {value: 0, source: assumed, reason: "off, chosen by experiments/tune_system_s.py --roll --only pra_slip_arrival pra_kick pra_kick_once_per_goal on tuning seed 100 (Table II failures at 5 mm/2 deg plus 2 mm/1 deg scored first): 0.4/0.45/0.5 N m scored 8/9/13 against 5 off; an earlier search (--roll-trials 2) had it cost 1 no_pbks, 1 torsion_free and 1 incremental seed-100 target at 0.45 N m; kept as an option"}
  breakaway_once_per_goal: {value: 1, source: assumed, reason: "chosen by experiments/tune_system_s.py --roll --only pra_slip_arrival pra_kick pra_kick_once_per_goal on tuning seed 100 (coordinate search, its targets never evaluated); no effect while breakaway_kick_Nm is 0"}
  breakaway_min_error_deg: {value: 2.0, source: assumed,
    reason: "no kick closer to the reference than this (~13x the 0.15 deg angle noise): nearer, the hand-off and the error-direction feed-forward act, so a rotor at rest near its reference is never kicked"}
  breakaway_window_cycles: {value: 3.0, source: assumed,
    reason: "stuck = moved less than the slip-release threshold (0.5 deg) over 3 cycles: a rotor crawling with a 3 deg/s roll (0.9 deg in 0.3 s) is sliding, not stuck, while 0.5 deg is still > 2x the difference of two noisy angles"}

measurement_gate:
  rotation_tol: {value: 1.0e-3, source: assumed,
    reason: "max |R^T R - I| and |last row - [0 0 0 1]| of a measured pose: mocap rotations are orthonormal to ~1e-15, a marker swap or a scaled frame is off by > 1e-2"}
  stroke_margin_deg: {value: 5.0, source: assumed,
    reason: "theta_rot may read beyond the 270 deg stroke by the rotor-body noise (0.15 deg RMS) and end-stop compliance; 5 deg is far above both, far below a marker swap"}
  max_ee_speed_m_per_s: {value: 2.37, source: assumed, reason: "3 x the peak true rate over 3 tuning-seed-100 targets, every preset under qpsoft on the default plant (experiments/derive_gate_bounds.py)"}
  max_angular_rate_deg_per_s: {value: 393, source: assumed, reason: "3 x the peak true rate over 3 tuning-seed-100 targets, every preset under qpsoft on the default plant (experiments/derive_gate_bounds.py)"}
  max_pra_rate_deg_per_s: {value: 3000.0, source: assumed,
    reason: "physics, not the closed loop: the vane rotor under the full +/-0.45 MPa differential (7.5 N m on the rotor and arm inertia) reaches ~2100 deg/s in open loop; the closed-loop peak on tuning seed 100 was 290 deg/s (experiments/derive_gate_bounds.py), and a bound of 3x that rejected valid frames after held commands in the fault tests"}
  noise_allowance_mm: {value: 10.0, source: assumed,
    reason: "on top of the motion bound: 0.2 mm RMS marker noise plus the rotor-heading noise (0.15 deg at a 0.55 m reach ~1.4 mm) in the arm frame, > 7 sigma"}
  noise_allowance_deg: {value: 2.0, source: assumed,
    reason: "on top of the rate bounds: 0.1 deg end-effector and 0.15 deg rotor-body orientation noise, > 10 sigma"}
  jump_horizon_s: {value: 0.1, source: assumed,
    reason: "one control period: the bound grows with the elapsed time up to this (2.37 m/s x 0.1 s + 10 mm = 0.25 m), so a frame after a gap is still held to a bounded motion; at two periods (0.48 m) a 0.5 m marker jump whose direction opposed the tip's own motion since the last accepted frame passed (5 of 198 in the 10 000-cycle soak); the largest true motion over a 0.3 s gap (0.79 m/s peak) is 0.24 m, and a real larger move is re-acquired through the safe state"}
  reject_limit: {value: 5, source: assumed,
    reason: "5 consecutive rejects (0.5 s at 10 Hz) enter the safe state (arm and PRA pressures held); at a 20 % corruption rate this happens ~3 times in 10 000 cycles"}
  recover_frames: {value: 3, source: assumed,
    reason: "3 consecutive frames, each later than and within the jump bound of the one before, end the safe state: an isolated outlier cannot, a real pose does in 0.3 s"}
