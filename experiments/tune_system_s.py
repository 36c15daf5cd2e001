"""Choose the System S controller gains on the tuning seed (never an evaluation seed) and,
with ``--write``, record them in models/hpn_control.yaml. See qpsoft.experiments.tuning.

    python experiments/tune_system_s.py --targets 6 --out results/tuning
    python experiments/tune_system_s.py --targets 6 --out results/tuning --write
    python experiments/tune_system_s.py --roll --roll-trials 2 --out results/tuning_roll --write
    python experiments/tune_system_s.py --roll --roll-trials 2 --only pra_rate_ff arm_rate_ff --write
    python experiments/tune_system_s.py --roll --roll-targets 30 --only pbks_progress_margin pra_handoff_arrival --write
    python experiments/tune_system_s.py --goal-lead --roll-trials 3 --out results/tuning_goal_lead --write
    python experiments/tune_system_s.py --settled --out results/tuning_settled --write
    python experiments/tune_system_s.py --algorithm paper --targets 4 --out results/tuning_paper --write
    python experiments/tune_system_s.py --algorithm paper --only pinv_length_scale arm_ki --targets 4 --write
    python experiments/tune_system_s.py --algorithm paper --start pinv_length_scale=0.001 \
        --only pra_kp pra_ki pra_kd pinv_length_scale --targets 4 --write
"""

import json
import sys
import time

from qpsoft.errors import InputError
from qpsoft.experiments.cli_args import ArgumentParser, non_negative_int, positive_int, report_errors
from qpsoft.experiments.output import check_out_dir
from qpsoft.experiments.tuning import (
    DEFAULT_GRID,
    PAPER_GRID,
    PAPER_PRESETS,
    ROLL_GRID,
    TUNING_SEED,
    tune,
    tune_roll,
    write_gains,
    write_model_values,
)
from qpsoft.experiments.tuning_moving_goal import tune_goal_lead
from qpsoft.experiments.tuning_settled import SETTLED_GRID, tune_settled

QUICK = {"targets": 1, "regulation_s": 5.0, "grid": {"pra_kp": (0.02, 0.05)}}


def _start(items: list[str] | None) -> dict[str, float]:
    """``NAME=VALUE`` pairs of ``--start`` as a dict (InputError naming a malformed one)."""
    out = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        try:
            out[name] = float(value)
        except ValueError:
            sep = ""
        if not sep or not name:
            raise InputError(f"--start: expected NAME=VALUE, got {item!r}")
    return out


def _write_record(out, res, start: float) -> None:
    """The search's settings, choice and history (with its wall time [s]) as ``out/tuning.json``."""
    doc = {"settings": res.settings, "best": res.best, "best_score": res.best_score,
           "history": [{"candidate": c, "score": s} for c, s in res.history],
           "wall_s": round(time.perf_counter() - start, 1)}
    (out / "tuning.json").write_text(json.dumps(doc, indent=2))


def _goal_lead(args, out, start: float) -> int:
    """``--goal-lead``: tune_goal_lead on the tuning seed; with ``--write`` the chosen λ goes into the model file."""
    res = tune_goal_lead(seed=args.seed, n_trials=args.roll_trials, workers=args.workers,
                         progress=not args.no_progress, **({"grid": (0.0, 0.5)} if args.quick else {}))
    _write_record(out, res, start)
    print(f"chosen: {res.best}  score (plateau, own) {res.best_score}")
    if args.write and not args.quick:
        lam = res.best["pra_goal_lead"]
        rows = "; ".join(f"{c['pra_goal_lead']:g}: {max(s[2]):.2f} mm / {max(s[3]):.2f} deg" for c, s in res.history)
        reason = (f"beyond the paper (0: off; qpsoft algorithm only, with the rate feed-forward): while a time-indexed goal "
                  f"moves, the rotor is sent toward theta_d + lead (theta_g - theta_d), taking a share of PBKS's lag behind "
                  f"the goal's PRA angle so that the lag and the off-path intermediate arm reference decay; it fades "
                  f"with the goal's motion like the rate feed-forward, no effect on "
                  f"a fixed goal. Chosen by experiments/tune_system_s.py --goal-lead --roll-trials {args.roll_trials} on "
                  f"tuning seed {args.seed} (worst of {args.roll_trials} noise seeds of the Fig. 9 roll and of the grid "
                  f"neighbours, its targets never evaluated); worst seed's mean position / non-roll error per lead: {rows}")
        print(f"wrote {write_model_values({'pra.moving_goal_lead': lam}, reason)}")
    return 0


def _settled(args, out, start: float) -> int:
    """``--settled``: tune_settled on the tuning seed; with ``--write`` the chosen arm gains and dead-band go
    into the model file."""
    over = {"n_targets": 1, "regulation_s": 11.0, "grid": {"arm_deadband": (0.0, 0.5)}} if args.quick else {}
    if args.only and not args.quick:
        if set(args.only) - set(SETTLED_GRID):
            raise InputError(f"--only: not settled-phase gains: {sorted(set(args.only) - set(SETTLED_GRID))}")
        over = {"grid": {k: SETTLED_GRID[k] for k in args.only}}  # in the order given
    res = tune_settled(seed=args.seed, workers=args.workers, progress=not args.no_progress,
                       **{"n_targets": args.settled_targets, **over})
    _write_record(out, res, start)
    print(f"chosen: {res.best}  score (misses Fig. 9/8 bar, failures, hunt share, steady mm) {res.best_score}")
    if args.write and not args.quick:
        rows = "; ".join(f"{', '.join(f'{k} {v:g}' for k, v in c.items())}: {s[1]} failures (full {s[4]['full_failures']}), "
                         f"hunt {s[2]:.4f} (full {s[4]['full_hunt']:.4f}), steady {s[3]:.2f} mm, Fig. 9 "
                         f"{s[4]['fig9_mm_deg'][0]:.2f} mm / {s[4]['fig9_mm_deg'][1]:.2f} deg, Fig. 8 "
                         f"{s[4]['fig8_overshoot_mm']:.2f} mm" for c, s in res.history)
        only = " --only " + " ".join(args.only) if args.only else ""
        reason = (f"chosen by experiments/tune_system_s.py --settled{only} on tuning seed {args.seed} (coordinate search over "
                  f"{', '.join(res.settings['grid'])} from the file values, {args.settled_targets} Table II targets x full, "
                  f"no_pbks, torsion_free, 30 s, its targets never evaluated; score: the Fig. 9/8 bars met, failures at "
                  f"5 mm/2 deg plus 2 mm/1 deg, share of the last 10 s outside 2 mm/1 deg, mean steady error); shared by "
                  f"all presets. Record: {rows}")
        b = res.best
        keys = {"arm_kp": "arm.kp", "arm_ki": "arm.ki", "arm_deadband_pos": "arm.deadband_mm",
                "arm_deadband_rot": "arm.deadband_deg"}
        values = {keys[k]: ([v] * 6 if k in ("arm_kp", "arm_ki") else v) for k, v in b.items()}
        print(f"wrote {write_model_values(values, reason)}")
    return 0


def main(argv: list[str]) -> int:
    ap = ArgumentParser(prog="tune_system_s", description="Tune the System S gains on the tuning seed.")
    ap.add_argument("--targets", type=positive_int, default=6, help="tuning targets (default 6)")
    ap.add_argument("--seed", type=non_negative_int, default=TUNING_SEED, help=f"tuning seed (default {TUNING_SEED})")
    ap.add_argument("--algorithm", choices=["qpsoft", "paper"], default="qpsoft",
                    help="whose gains are tuned and written (paper: its own section, scored on the paper "
                         "algorithm with all four presets unless --presets says otherwise; default qpsoft)")
    ap.add_argument("--presets", nargs="+", default=None, help="presets scored (default: full; paper: all four)")
    ap.add_argument("--algorithms", nargs="+", default=None, choices=["qpsoft", "paper"],
                    help="algorithms scored (default: the one of --algorithm)")
    ap.add_argument("--regulation-s", type=float, default=20.0, help="regulation time per target [s]")
    ap.add_argument("--workers", type=positive_int, default=None, help="worker processes (default: all cores)")
    ap.add_argument("--out", default="results/tuning", help="output folder")
    ap.add_argument("--quick", action="store_true", help="a smoke run: 1 target, 5 s, two candidates (never written)")
    ap.add_argument("--no-progress", action="store_true", help="no per-candidate lines")
    ap.add_argument("--write", action="store_true", help="write the chosen gains into models/hpn_control.yaml")
    ap.add_argument("--roll", action="store_true",
                    help="choose the tracking aids (rotor-bounded PBKS progress, hand-off arrival, slip arrival, breakaway "
                         "kick, rate feed-forwards) on Fig. 9 and Fig. 8 "
                         "of the tuning seed instead")
    ap.add_argument("--goal-lead", action="store_true",
                    help="choose the PRA's moving-goal lead (pra.moving_goal_lead) on the Fig. 9 roll of the tuning "
                         "seed instead (qpsoft.experiments.tuning_moving_goal)")
    ap.add_argument("--settled", action="store_true",
                    help="choose the arm loop's gains and dead-band (arm.kp, arm.ki, arm.deadband_*) for the settled "
                         "phase of the tuning seed's Table II instead (qpsoft.experiments.tuning_settled)")
    ap.add_argument("--settled-targets", type=positive_int, default=30,
                    help="Table II targets of the settled-phase tuning (default 30)")
    ap.add_argument("--roll-trials", type=positive_int, default=1, help="noise seeds of the roll tuning (default 1)")
    ap.add_argument("--roll-targets", type=positive_int, default=3,
                    help="Table II targets whose failures (5 mm/2 deg plus 2 mm/1 deg, four presets) the roll tuning "
                         "scores first (default 3; 30: the whole tuning-seed Table II)")
    ap.add_argument("--only", nargs="+", default=None,
                    help="search only these gains of the grid, in this order (the others stay as in the model "
                         "file); with --algorithm paper 'pinv_length_scale' is the metric of its pseudoinverses")
    ap.add_argument("--start", nargs="+", default=None, metavar="NAME=VALUE",
                    help="start the coordinate search here instead of the model file's values (file units)")
    args = ap.parse_args(argv)

    def run() -> int:
        out = check_out_dir(args.out)
        quick = QUICK if args.quick else {}
        start = time.perf_counter()
        paper = args.algorithm == "paper"
        if paper and (args.roll or args.goal_lead):
            raise InputError("--roll and --goal-lead tune qpsoft tracking aids; the paper algorithm has none")
        if paper and args.settled:
            raise InputError("--settled tunes the qpsoft arm loop; the paper algorithm's gains are tuned without it")
        if args.goal_lead:
            return _goal_lead(args, out, start)
        if args.settled:
            return _settled(args, out, start)
        presets = args.presets or (list(PAPER_PRESETS) if paper else ["full"])
        algorithms = args.algorithms or [args.algorithm]
        if args.roll:
            grid = {"pra_kick": (0.0, 0.4)} if args.quick else None
            if args.only and not args.quick:
                grid = {k: ROLL_GRID[k] for k in args.only if k in ROLL_GRID}  # in the order given
                if set(args.only) - set(grid):
                    raise InputError(f"--only: not tracking gains: {sorted(set(args.only) - set(grid))}")
            res = tune_roll(seed=args.seed, n_trials=args.roll_trials, workers=args.workers, grid=grid,
                            progress=not args.no_progress, n_targets=args.roll_targets)
        else:
            grid = ({"pra_kp": (0.02, 0.05)} if args.quick else None)
            if args.only and not args.quick:
                full = PAPER_GRID if paper else DEFAULT_GRID
                grid = {k: full[k] for k in args.only if k in full}
                if set(args.only) - set(grid):
                    raise InputError(f"--only: not in the {args.algorithm} grid: {sorted(set(args.only) - set(grid))}")
            res = tune(quick.get("targets", args.targets), presets, algorithms,
                       quick.get("regulation_s", args.regulation_s), seed=args.seed, grid=grid,
                       workers=args.workers, progress=not args.no_progress, gains=args.algorithm,
                       start=_start(args.start))
        _write_record(out, res, start)
        what = "(Table II failures of full, of all presets, normalised sum, Fig. 9 position [mm], Fig. 8 overshoot [mm])" if args.roll else "(failures, time inside 5 mm/2 deg [s], steady [mm])"
        print(f"chosen: {res.best}  score {what} {res.best_score}")
        if args.write and not args.quick:
            how = " ".join(["--roll" if args.roll else ("--algorithm paper" if paper else "")]
                           + (["--roll-targets", str(args.roll_targets)] if args.roll and args.roll_targets != 3 else [])
                           + (["--start", *args.start] if args.start else [])
                           + (["--only", *args.only] if args.only else [])).strip()
            print(f"wrote {write_gains(res.best, args.seed, how=how, algorithm=args.algorithm)}")
        return 0

    return report_errors("tune_system_s", run)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
