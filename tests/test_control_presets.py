"""Presets as data: validation when built, the registry, solver settings on the stages, the paper
algorithm, and a fifth preset that runs without any change to the cycle."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control import presets as presets_mod
from qpsoft.control.controller import PRESETS, SoftArmController, SolverConfig, get_preset
from qpsoft.control.presets import ArmSpec, EstimationSpec, GlobalIKSpec, Preset, PRASpec, SyncSpec
from qpsoft.control.stages import IncrementalReference, PassThrough, PBKSSynchronizer
from qpsoft.errors import InputError, UnknownSolverError
from qpsoft.robots.hpn import HPNArm
from qpsoft.sim.hpn_plant import make_plant

T_INITIAL = lie.pose_from_user([0.0, 450.0, 300.0, -90.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def test_the_four_table2_presets_are_registered() -> None:
    assert list(PRESETS) == ["full", "no_pbks", "torsion_free", "incremental"]
    assert get_preset("full").sync.variant == "pbks" and get_preset("full").global_ik is not None
    assert get_preset("no_pbks").sync.variant == "pass_through"
    assert not get_preset("torsion_free").torsion
    inc = get_preset("incremental")
    assert inc.global_ik is None and inc.sync.variant == "incremental" and not inc.pra.handoff
    with pytest.raises(InputError, match="unknown preset 'fastest'"):
        get_preset("fastest")
    with pytest.raises(InputError, match="algorithm"):
        get_preset("full", algorithm="fast")


@pytest.mark.parametrize("kwargs,match", [
    ({"global_ik": None}, "no global IK but synchronizer 'pbks'"),
    ({"global_ik": None, "sync": SyncSpec("pass_through"), "pra": PRASpec(handoff=False)},
     "no global IK but synchronizer 'pass_through'"),
    ({"sync": SyncSpec("incremental")}, "global IK with the 'incremental' synchronizer"),
    ({"global_ik": None, "sync": SyncSpec("incremental")}, "PRA hand-off re-solves global IK"),
    ({"jacobian": "complex"}, "jacobian"),
    ({"algorithm": "fastest"}, "algorithm"),
])
def test_impossible_combinations_raise_naming_the_conflict(kwargs: dict, match: str) -> None:
    with pytest.raises(InputError, match=match):
        Preset("odd", **kwargs)


@pytest.mark.parametrize("build,match", [
    (lambda: SyncSpec("offline"), "synchronizer variant"),
    (lambda: SyncSpec(mode="offline"), "PBKS mode"),
    (lambda: SyncSpec(exact_solver="nlp:ipopt"), "only used by the 'exact' mode"),
    (lambda: SyncSpec(mode="exact", exact_solver="ipopt"), "unknown optimisation method 'ipopt'"),
    (lambda: SyncSpec(mode="exact", exact_solver="qp:daqp"), "must be 'nlp:<solver>'"),
    (lambda: GlobalIKSpec(method="newton"), "unknown optimisation method 'newton'"),
    (lambda: GlobalIKSpec(method="qp:"), "unknown optimisation method"),
    (lambda: GlobalIKSpec(limits="tight"), "ik_limits"),
    (lambda: GlobalIKSpec(step_size=1.5), "step size"),
    (lambda: EstimationSpec(step_size=0.0), "step size"),
    (lambda: ArmSpec(allocation="nlp:ipopt"), "allocation must be 'pinv' or 'qp:<solver>'"),
])
def test_stage_specs_validate_their_settings(build, match: str) -> None:
    with pytest.raises(InputError, match=match):
        build()


def test_solver_availability_is_checked_when_the_stages_are_built(arm: HPNArm) -> None:
    bad = replace(get_preset("full"), global_ik=GlobalIKSpec("qp:no_such_solver"))
    with pytest.raises(UnknownSolverError):
        SoftArmController(arm, preset=bad)


def test_solver_config_sets_the_stage_settings_and_keeps_the_structure() -> None:
    cfg = SolverConfig(ik="nlp:ipopt", allocation="pinv", jacobian="fd", estimation_warm_start=True,
                       step_size=0.5, pbks_mode="exact", unwrap_phase=False, ik_limits="model", ik_warm_start=True)
    full = cfg.configure(get_preset("full"))
    assert full.global_ik == GlobalIKSpec("nlp:ipopt", "model", True, 0.5)
    assert full.estimation == EstimationSpec(True, 0.5)
    assert full.sync == SyncSpec("pbks", "exact", False, "nlp:ipopt")  # the exact reading uses the IK's NLP solver
    assert full.arm == ArmSpec("pinv", True) and full.jacobian == "fd" and full.pra == PRASpec()
    inc = cfg.configure(get_preset("incremental"))
    assert inc.global_ik is None and inc.sync.variant == "incremental" and inc.pra == get_preset("incremental").pra
    # the default knob set is each registered preset as it stands
    for name, preset in PRESETS.items():
        assert SolverConfig().configure(preset) == preset, name


def test_paper_algorithm_puts_every_stage_in_its_paper_form() -> None:
    for name in PRESETS:
        qp, paper = get_preset(name), get_preset(name, algorithm="paper")
        assert paper.algorithm == "paper" and qp.algorithm == "qpsoft"
        assert paper.name == qp.name and paper.torsion == qp.torsion and paper.sync.variant == qp.sync.variant
        assert paper.estimation == EstimationSpec.paper() and paper.arm == ArmSpec.paper()
        assert paper.pra == PRASpec.paper() and paper.jacobian == "fd"
        assert paper.global_ik == (None if qp.global_ik is None else GlobalIKSpec.paper())
        assert paper.sync.mode == "realtime" and not paper.sync.unwrap_phase
    assert GlobalIKSpec.paper().method == "pinv" and ArmSpec.paper().allocation == "pinv"
    assert PRASpec.paper() == PRASpec(False, False, False, False, False)  # no stiction or tracking aid
    # Sec. IV: IK from q_n every cycle (no plan, no warm start), valves clip (no rate scaling, no step cap)
    ik = GlobalIKSpec.paper()
    assert not ik.plan and not ik.warm_start and GlobalIKSpec().plan
    assert not ArmSpec.paper().rate_limit and not ArmSpec.paper().limit_step and ArmSpec().rate_limit
    assert not ArmSpec.paper().rate_feedforward and ArmSpec().rate_feedforward
    assert not ArmSpec.paper().deadband and ArmSpec().deadband


def test_the_paper_algorithm_runs_its_own_small_step_budget(arm: HPNArm) -> None:
    """α ≪ 1 and a budget that converges, from the settings' ``paper`` section; ours keeps its own."""
    paper, ours = SoftArmController(arm, algorithm="paper"), SoftArmController(arm)
    p = paper.params
    assert paper.est_settings == p.paper_estimation and paper.ik_settings == p.paper_ik
    assert paper.est_settings.step_size <= 0.2 and paper.est_settings.max_iters >= 300
    assert (paper.est_settings.tol_pos, paper.est_settings.tol_rot) == (p.estimation.tol_pos, p.estimation.tol_rot)
    assert ours.est_settings == p.estimation and ours.ik_settings == p.ik
    assert not paper.allocator.rate_limit and ours.allocator.rate_limit


def test_controller_takes_a_name_an_object_or_the_paper_algorithm(arm: HPNArm) -> None:
    assert SoftArmController(arm).preset == get_preset("full")
    by_object = SoftArmController(arm, preset=get_preset("no_pbks"))
    assert isinstance(by_object.stages.sync, PassThrough) and not isinstance(by_object.stages.sync, PBKSSynchronizer)
    paper = SoftArmController(arm, preset="incremental", algorithm="paper")
    assert paper.preset == get_preset("incremental", "paper")
    assert isinstance(paper.stages.sync, IncrementalReference) and paper.stages.global_ik is None
    assert paper.jac.kind == "fd" and paper.allocator.method == "pinv"
    with pytest.raises(InputError, match="fixes every solver setting"):
        SoftArmController(arm, preset="full", algorithm="paper", solvers=SolverConfig())


def test_a_fifth_preset_is_one_registry_entry(arm: HPNArm, monkeypatch: pytest.MonkeyPatch) -> None:
    """A new configuration from data only: model-limited bounded IK with a warm start, exact PBKS,
    pseudoinverse allocation and only the friction feed-forward; it runs a cycle unchanged."""
    fifth = Preset("exact_pbks", "exact PBKS, model limits, friction feed-forward only",
                   global_ik=GlobalIKSpec("qp:daqp", "model", warm_start=True), sync=SyncSpec("pbks", "exact"),
                   arm=ArmSpec("pinv"), pra=PRASpec(handoff=False, slip_release=False))
    monkeypatch.setitem(presets_mod.PRESETS, fifth.name, fifth)
    ctrl = SoftArmController(arm, preset="exact_pbks")
    st = ctrl.stages
    assert st.global_ik is not None and st.global_ik.limits_kind == "model" and st.global_ik.warm_start
    assert ctrl.pbks is not None and ctrl.pbks.mode == "exact"
    assert st.pra.handoff is None and st.pra.slip is None and st.pra.friction is not None
    plant = make_plant("nominal")
    plant.reset()
    ctrl.reset(plant.truth().arm_commands_Pa, plant.truth().pra_commands_Pa)
    ctrl.set_goal(T_INITIAL)
    for _ in range(3):
        cmd = ctrl.step(plant.measure())
        p, pra = arm.params, arm.params.pra
        assert np.all((cmd.arm_pressures >= p.p_min) & (cmd.arm_pressures <= p.p_max))
        assert np.all((cmd.pra_pressures >= pra.p_min) & (cmd.pra_pressures <= pra.p_max))
        assert cmd.status.ik_status and cmd.status.pbks_status
        assert set(cmd.status.timings) == {"estimation", "global_ik", "sync", "arm", "pra"}
        plant.command(cmd.arm_pressures, cmd.pra_pressures)
        plant.advance(ctrl.params.period)
    assert st.global_ik.q_g_prev is not None  # the warm start it asked for is kept
