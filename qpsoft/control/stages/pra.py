"""The PRA controller (Sec. IV-B.3): Eq. (13) incremental PID, Eq. (14) antagonistic allocation,
and the three stiction aids beyond the paper, each an optional part:

* :class:`PRAHandoff` — a PRA goal increment too small to overcome stiction is handed to the arm
  (global IK re-solved with θ_rot held); optionally only once a new goal's rotor has first arrived
  near the goal's PRA angle, so the remainder of a large move stays the PRA's; optionally with the
  arm bending the handed-off roll, resumed once a time-indexed goal holds still, or handed back to
  the PRA when the arm does not close it;
* :class:`SlipRelease` — when the rotor breaks free toward θ_d and would pass it within a few
  cycles, the torque built up against stiction is dropped;
* :class:`FrictionFeedForward` — the expected Coulomb friction added in the direction of the error
  (on the command only, not integrated);
* :class:`BreakawayKick` — a rotor that sticks while its error is large gets the static
  (breakaway) friction torque in the error's direction at once, instead of the PID winding up to it;
* :class:`RateFeedForward` — while the reference θ_d moves (a time-indexed roll), the kinetic
  friction torque in the direction of its motion, so a rotor that is sliding with the reference is
  kept sliding instead of stopping and sticking again (on the command only, not integrated); with
  it, the moving-goal lead (``params.pra_goal_lead``, see :meth:`PRAController.step`): the rotor
  takes a share of PBKS's lag behind the moving goal's PRA angle θ_g.
"""

from __future__ import annotations

import numpy as np

from ... import lie
from ...robots.hpn import PRAParams
from ..allocation import IncrementalPID, allocate_pra
from ..iterative import IterResult
from ..params import ControlParams
from .cycle import StepStatus
from .global_ik import IKSolve


class PRAHandoff:
    """Hold the PRA and let the arm take a goal increment below ``threshold`` [rad].

    With ``arrival`` > 0 [rad] (beyond the paper, like the hand-off itself) a new goal's large PRA move
    (first increment ≥ ``threshold``) is the PRA's to finish: no hand-off until the rotor has first
    come within ``arrival`` of the goal's PRA angle θ_g (:meth:`observe`); a move small from the
    start is handed off as before. Otherwise a stick-slip rotor that sticks a few degrees short of
    θ_g during a large move hands that remainder of the roll to the arm, which takes it slowly (an
    orientation error left at 30 s).

    The held IK (J̃_c of Eq. 9, no torsion) plans the handed-off roll through the arm's bending; with
    ``bending`` the arm step follows it that way (:attr:`arm_bends`, the Eq. 11 step through the
    actuated columns), where the torsion-aware J_c⁺ gives most of the roll error to the torsion
    coordinates, which no pressure moves (Eq. 12): the roll then closes at a few hundredths of a
    degree per second.

    With ``resume`` a hand-off suspended for a time-indexed goal resumes once the goal pose has held
    still for ``window`` [s] (the reference's hold), so a rotor that stick-slips to rest off its
    reference at the end of the motion is held and the arm takes the rest.

    With ``rate`` > 0 [rad/s] the hand-off watches what it hands over: every ``window`` [s] of a
    hand-off the free IK's PRA increment |θ_g^free − θ_n| (the roll remainder the PRA would take) is
    measured again, and if the arm has closed less than ``rate`` · ``window`` of it while more than that
    is left, the remainder goes back to the PRA (the free IK), with no new hand-off until the rotor has
    taken half of it (:meth:`observe`).
    """

    def __init__(self, threshold: float, arrival: float = 0.0, rate: float = 0.0, window: float = 2.0,
                 period: float = 0.1, bending: bool = False, resume: bool = False) -> None:
        self.threshold, self.arrival, self.rate, self.bending = threshold, arrival, rate, bending
        self.resume = resume  # a suspended hand-off resumes once the moving goal has stopped for a window
        self.T_prev: np.ndarray | None = None  # last cycle's goal pose (``resume``)
        self.still_k = 0  # [cycles] the goal pose has not changed (``resume``)
        self.holding = False  # this cycle's global IK is the held one (the PRA keeps θ_n)
        self.window_cycles = max(1, round(window / period))  # [cycles] the progress window
        self.least = rate * self.window_cycles * period  # [rad] the least progress over a window
        self.active = False  # the arm took over the last increment and keeps it while the held IK converges
        self.suspended = False  # the goal moves (time-indexed reference): no hand-off until a new goal
        self.deferred = arrival > 0.0  # a new goal's PRA move has not yet arrived: no hand-off
        self.first = True  # the first decision since the goal was set (the move's size is judged there)
        self.watched = 0.0  # [rad] the roll remainder at the start of this progress window
        self.watch_k = 0  # [cycles] into this progress window
        self.returned = 0.0  # [rad] a remainder handed back to the PRA: no hand-off until it took half (0: none)

    def __repr__(self) -> str:
        return (f"PRAHandoff(threshold={np.degrees(self.threshold):.2f} deg, arrival={np.degrees(self.arrival):.2f} deg, "
                f"rate={np.degrees(self.rate):.3g} deg/s over {self.window_cycles} cycles, bending={self.bending}, "
                f"resume={self.resume})")

    @property
    def arm_bends(self) -> bool:
        """The arm step should take this cycle's roll through its actuated (bending) coordinates: the PRA
        is held and the held IK (J̃_c, Eq. 9: no torsion) planned the roll that way (``bending``)."""
        return self.bending and self.holding

    def reset(self) -> None:
        """No hand-off in progress (and none suspended); a new move must first arrive (``arrival``)."""
        self.active = False
        self.suspended = False
        self.deferred = self.arrival > 0.0
        self.first = True
        self.returned = 0.0
        self.holding = False
        self.T_prev, self.still_k = None, 0

    def observe(self, theta_g: float, theta_n: float) -> None:
        """The goal's PRA angle θ_g and the measured θ_n [rad] of this cycle: the first arrival
        within ``arrival`` ends the deferral until the next goal, and a rotor that has taken half of
        a remainder handed back may hand off again."""
        if self.deferred and abs(theta_g - theta_n) < self.arrival:
            self.deferred = False
        if self.returned > 0.0 and abs(theta_g - theta_n) < 0.5 * self.returned:
            self.returned = 0.0

    def _goal_stopped(self, T_goal: np.ndarray) -> bool:
        """With ``resume``: a time-indexed goal (suspended hand-off) has held the same pose for a window,
        so it is regulated as a fixed goal; the PRA's stick-slip there would otherwise leave a rotor
        stuck a few degrees from θ_d, the tool off by that angle times its radius."""
        if not self.resume:
            return False
        same = self.T_prev is not None and np.array_equal(T_goal, self.T_prev)
        self.still_k = self.still_k + 1 if same else 0
        self.T_prev = np.array(T_goal, dtype=float)
        return self.still_k >= self.window_cycles

    def _start_watch(self, remainder: float) -> None:
        """A hand-off of ``remainder`` [rad] begins: its first progress window."""
        self.watched, self.watch_k = remainder, 0

    def _stalled(self, solve: IKSolve, q_n: np.ndarray, T_goal: np.ndarray, theta_n: float) -> IterResult | None:
        """At the end of a progress window, the free IK if the arm closed less than ``rate`` · window
        of the roll remainder while more than that is left (hand it back), else None."""
        if self.rate <= 0.0:
            return None
        self.watch_k += 1
        if self.watch_k < self.window_cycles:
            return None
        free = solve(q_n, T_goal)
        left = abs(free.q[0] - theta_n)
        if left > self.least and self.watched - left < self.least:
            return free
        self._start_watch(left)
        return None

    def solve(self, solve: IKSolve, q_n: np.ndarray, T_goal: np.ndarray, theta_n: float, arm_saturated: bool,
              status: StepStatus) -> IterResult:
        """Global IK with the hand-off: the held solve while it converges (and, with ``rate``, while
        the arm closes the roll remainder), else the free one (only the free one while suspended,
        deferred or handed back); :attr:`holding` says which."""
        n = len(status.fallbacks)
        ik = self._decide(solve, q_n, T_goal, theta_n, arm_saturated, status)
        self.holding = "pra_handoff" in status.fallbacks[n:]
        return ik

    def _decide(self, solve: IKSolve, q_n: np.ndarray, T_goal: np.ndarray, theta_n: float, arm_saturated: bool,
                status: StepStatus) -> IterResult:
        """:meth:`solve`'s decision."""
        if (self.suspended and not self._goal_stopped(T_goal)) or self.returned > 0.0:
            return solve(q_n, T_goal)
        free = None
        if self.deferred:
            free = solve(q_n, T_goal)
            if not (self.first and abs(free.q[0] - theta_n) < self.threshold):
                self.first = False
                return free
            self.deferred = False  # the new goal's PRA move is small from the start: hand-off as before
        self.first = False
        if self.active and not arm_saturated:
            back = self._stalled(solve, q_n, T_goal, theta_n)
            if back is not None:
                # the arm does not close the roll at a useful rate: the PRA takes it
                self.active, self.returned = False, abs(back.q[0] - theta_n)
                status.fallbacks.append("pra_handoff_returned")
                return back
            held = solve(q_n, T_goal, hold_rot=True)
            if held.converged:
                status.fallbacks.append("pra_handoff")
                return held
        self.active = False
        ik = solve(q_n, T_goal) if free is None else free
        if 0.0 < abs(ik.q[0] - theta_n) < self.threshold and not arm_saturated:
            # a PRA increment this small would stick-slip: hold the PRA, the arm takes the rest
            # (unless the arm's pressures already saturate: then only the PRA can help)
            held = solve(q_n, T_goal, hold_rot=True)
            if held.converged or lie.error_norms(held.residual) <= lie.error_norms(ik.residual):
                self.active = held.converged
                if self.active:
                    self._start_watch(abs(ik.q[0] - theta_n))
                status.fallbacks.append("pra_handoff")
                return held
        return ik


class SlipRelease:
    """Drop the differential pressure when the rotor breaks free toward θ_d and would overshoot.

    Args:
        threshold: [rad] per-cycle motion that counts as breaking free (0: never).
        lookahead: [cycles] release only when θ_d is this few cycles of the current motion away.
    """

    def __init__(self, threshold: float, lookahead: float) -> None:
        self.threshold, self.lookahead = threshold, lookahead
        self.theta_prev: float | None = None

    def __repr__(self) -> str:
        return (f"SlipRelease(threshold={np.degrees(self.threshold):.2f} deg, "
                f"lookahead={self.lookahead} cycles)")

    def reset(self) -> None:
        """Forget the previous angle."""
        self.theta_prev = None

    def apply(self, p_pra: np.ndarray, theta_n: float, e_rot: float, status: StepStatus) -> np.ndarray:
        """The PID state [p_r, p_l] [Pa], with the differential dropped on a breakaway."""
        moved = theta_n - self.theta_prev if self.theta_prev is not None else 0.0
        self.theta_prev = theta_n
        push = p_pra[0] - p_pra[1]
        if (self.threshold > 0.0 and abs(moved) > self.threshold and moved * e_rot > 0.0 and push * e_rot > 0.0
                and abs(e_rot) < self.lookahead * abs(moved)):
            # the rotor broke free toward the reference and, at this pace, passes it within a few cycles:
            # drop the torque built up against stiction, which would carry it past (stick-slip
            # hunting). A rotor winding up a held load keeps a large error and is left alone.
            mean = 0.5 * (p_pra[0] + p_pra[1])
            status.fallbacks.append("pra_slip_release")
            return np.array([mean, mean])
        return p_pra


class FrictionFeedForward:
    """ΔP_ff = τ_f / k_τ · tanh(e / band): the seal friction τ_f [N·m] in the error's direction."""

    def __init__(self, torque: float, band: float) -> None:
        self.torque, self.band = torque, band

    def __repr__(self) -> str:
        return f"FrictionFeedForward(torque={self.torque} N m, band={np.degrees(self.band):.2f} deg)"

    def differential(self, e_rot: float, pra: PRAParams) -> float:
        """The feed-forward differential pressure [Pa] for the angle error e_rot [rad]."""
        return self.torque / pra.k_tau * float(np.tanh(e_rot / self.band))


class BreakawayKick:
    """ΔP_kick = τ_s / k_τ · sign(e), the least differential sent, while the rotor is stuck (moved less than ``still`` [rad] over the
    last ``window`` cycles) and |e| ≥ ``min_error`` [rad]: the static friction τ_s [N·m] a stuck vane
    rotor needs to break free (Karnopp), sent at once instead of after the PID has wound up to it
    (during which the arm, paced by PBKS's k_min, sweeps the tool away). The window makes a rotor
    that crawls with a slow goal (3°/s: 0.3° a cycle) count as sliding, not stuck. Below
    ``min_error`` the hand-off and the error-direction feed-forward act, so a rotor at rest near its
    reference is never kicked.

    With ``once_per_goal`` only the first breakaway of a move is kicked: the kick is armed by a new
    goal (or a reset) and disarmed until the next one once the rotor has been seen sliding with
    |e| ≥ ``min_error`` (noise on a rotor at rest near θ_d does not disarm it). A rotor at rest that
    must start a large move gets the breakaway torque; one that sticks again while regulating near
    its goal is left to the PID and the error-direction feed-forward (a kick there limit-cycles
    around the reference).
    """

    def __init__(self, torque: float, min_error: float, still: float, window: int = 3,
                 once_per_goal: bool = False) -> None:
        self.torque, self.min_error, self.still, self.window = torque, min_error, still, max(1, int(window))
        self.once_per_goal = once_per_goal
        self.history: list[float] = []  # the last ``window`` measured angles [rad]
        self.armed = True  # a kick may still fire for this goal (``once_per_goal``)

    def __repr__(self) -> str:
        return (f"BreakawayKick(torque={self.torque} N m, min_error={np.degrees(self.min_error):.2f} deg, "
                f"still={np.degrees(self.still):.2f} deg over {self.window} cycles, "
                f"once_per_goal={self.once_per_goal})")

    def reset(self) -> None:
        """Forget the previous angles; a new move may be kicked again."""
        self.history = []
        self.armed = True

    def differential(self, e_rot: float, theta_n: float, pra: PRAParams) -> float | None:
        """The kick [Pa] for the error e_rot [rad] at the measured θ_n [rad], or None (no kick)."""
        moved = abs(theta_n - self.history[0]) if self.history else 0.0
        self.history = (self.history + [theta_n])[-self.window:]
        if self.once_per_goal and moved >= self.still and abs(e_rot) >= self.min_error:
            self.armed = False  # slid during the move: its first breakaway is over until the next goal
        if self.torque <= 0.0 or not self.armed or moved >= self.still or abs(e_rot) < self.min_error:
            return None
        return self.torque / pra.k_tau * float(np.sign(e_rot))


class RateFeedForward:
    """ΔP_ff = τ_c / k_τ · tanh(ω̂_g / ω_band): the kinetic (Coulomb) friction τ_c [N·m] in the direction
    the goal's PRA angle θ_g moves, ω̂_g [rad/s] its rate low-passed over ``smoothing`` cycles.

    A rotor sliding with a moving goal needs this torque (Karnopp: τ_c sign ω) whatever the sign of
    the momentary error, so while the goal moves it replaces the error-direction feed-forward (which
    would brake a rotor that is slightly ahead and let it stick again). With a fixed goal ω̂_g decays
    to 0 and the aid fades out: regulation to a static goal is left to the PID and the
    error-direction feed-forward.
    """

    def __init__(self, torque: float, band: float, smoothing: float, period: float) -> None:
        self.torque, self.band, self.smoothing, self.period = torque, band, smoothing, period
        self.theta_prev: float | None = None  # the goal's PRA angle last cycle [rad]
        self.rate = 0.0  # ω̂_g [rad/s]

    def __repr__(self) -> str:
        return (f"RateFeedForward(torque={self.torque} N m, band={np.degrees(self.band):.2f} deg/s, "
                f"smoothing={self.smoothing} cycles)")

    def reset(self) -> None:
        """No reference motion known."""
        self.theta_prev, self.rate = None, 0.0

    def direction(self, theta_g: float) -> float:
        """tanh(ω̂_g / ω_band) ∈ (−1, 1) after this cycle's goal angle θ_g [rad]: where, and how surely,
        the rotor is expected to move."""
        if self.theta_prev is not None:
            w = (theta_g - self.theta_prev) / self.period
            self.rate += (w - self.rate) / max(self.smoothing, 1.0)  # first-order low-pass
        self.theta_prev = theta_g
        return float(np.tanh(self.rate / self.band))

    def differential(self, direction: float, pra: PRAParams) -> float:
        """The feed-forward differential pressure [Pa] for ``direction`` (see :meth:`direction`)."""
        return self.torque / pra.k_tau * direction


class PRAController:
    """θ_d → [p_r, p_l]: Eq. (13) PID on e^rot = θ_d − θ_n, Eq. (14) allocation, optional aids."""

    def __init__(self, pra: PRAParams, params: ControlParams, handoff: PRAHandoff | None,
                 slip: SlipRelease | None, friction: FrictionFeedForward | None,
                 rate: RateFeedForward | None = None, kick: BreakawayKick | None = None) -> None:
        self.pra = pra
        self.pid = IncrementalPID(params.pra_kp, params.pra_ki, params.pra_kd)
        self.handoff, self.slip, self.friction, self.rate, self.kick = handoff, slip, friction, rate, kick
        if kick is not None:
            kick.once_per_goal = params.pra_kick_once_per_goal >= 0.5  # the setting (0/1) of the model file
        # [rad] after a new goal the slip release looks at the goal's PRA angle θ_g (not θ_d) until the
        # rotor first comes this close to it (0: always θ_d); see :meth:`step`
        self.arrival = params.pra_slip_arrival
        self.in_move = False  # a new goal's PRA move is under way (the rotor has not yet reached θ_g)
        self.p_pra = np.array([pra.bias, pra.bias])  # incremental PID state of Eq. (14) [Pa]
        self.p_pra_cmd = self.p_pra.copy()  # what was sent (state + friction feed-forward) [Pa]
        self.moving_goal = False  # the goal moves with a time-indexed reference (follow_moving_goal)
        # [-] share λ of θ_g − θ_d the rotor leads by while the goal moves; a moving-goal aid like the rate
        # feed-forward, so only with it (the paper algorithm has neither)
        self.lead = params.pra_goal_lead if rate is not None else 0.0

    def __repr__(self) -> str:
        return (f"PRAController(handoff={self.handoff}, slip={self.slip}, friction={self.friction}, "
                f"rate={self.rate}, kick={self.kick}, lead={self.lead})")

    def reset(self, p_pra: np.ndarray) -> None:
        """Start from the applied PRA pressures [p_r, p_l] [Pa]."""
        self.p_pra = p_pra.copy()
        self.p_pra_cmd = self.p_pra.copy()
        self.pid.reset()
        self.in_move = self.arrival > 0.0
        for aid in (self.handoff, self.slip, self.rate, self.kick):
            if aid is not None:
                aid.reset()

    def new_goal(self) -> None:
        """A new goal ends a hand-off in progress and the moving goal's rate feed-forward, and arms the
        breakaway kick for the move's first breakaway."""
        if self.handoff is not None:
            self.handoff.reset()
        if self.kick is not None:
            self.kick.reset()
        self.in_move = self.arrival > 0.0
        self.moving_goal = False
        if self.rate is not None:
            self.rate.reset()

    def follow_moving_goal(self) -> None:
        """The goal moves with a time-indexed reference: the per-cycle PRA increments are the
        motion's, not a small correction, so the hand-off is suspended until the next new goal, and
        the rate feed-forward acts."""
        self.moving_goal = True
        self.in_move = False  # a moving goal is tracked, not reached: the slip release acts as before
        if self.handoff is not None:
            self.handoff.active = False
            self.handoff.suspended = True

    def step(self, theta_d: float, theta_n: float, status: StepStatus, theta_g: float | None = None) -> float:
        """One cycle toward θ_d [rad] from the measured θ_n; returns θ_d clipped to the stroke.

        ``theta_g`` [rad], the goal's PRA angle this cycle (default θ_d), is what the rate
        feed-forward differentiates (only while the goal moves, :meth:`follow_moving_goal`): a moving
        goal keeps its rate while PBKS holds θ_d back.

        While the goal moves, the moving-goal lead λ (``lead`` > 0) sends the rotor toward
        θ_d + λ (θ_g − θ_d) instead. Alg. 1 step 4 moves θ_d by κ_arm (θ_g − θ_d) and the arm phase by
        κ_rot (φ_g − φ_d), each κ the other side's measured progress over its remaining distance: for a
        goal moving at a steady rate any lag is an equilibrium (κ = rate / lag), so the lag built up
        while the rotor breaks free at the start (~6° at 3°/s) is kept for the whole roll, and the
        intermediate arm reference q_d sits off the roll path (mm of position error). A rotor a share
        of that lag ahead raises κ_rot, the arm phase catches up, κ_arm follows and the lag decays.
        The lead fades with the goal's motion as the rate feed-forward does (λ |tanh(ω̂_g / ω_band)|): a
        goal that stops (the hold after a roll) is regulated with PBKS's θ_d, and with a fixed goal
        (regulation, Table II) it never acts."""
        moving = 0.0  # tanh(ω̂_g / ω_band): how surely the goal's PRA angle moves (0 with a fixed goal)
        if self.rate is not None and self.moving_goal:
            moving = self.rate.direction(theta_d if theta_g is None else theta_g)
        if self.lead > 0.0 and theta_g is not None:
            theta_d = theta_d + self.lead * abs(moving) * (theta_g - theta_d)
        lo, hi = self.pra.stroke
        theta_d = float(min(max(float(theta_d), lo), hi))  # np.clip of one float, the same value
        e_rot = theta_d - theta_n
        if self.handoff is not None:
            self.handoff.observe(theta_d if theta_g is None else theta_g, theta_n)
        if self.in_move and abs((theta_d if theta_g is None else theta_g) - theta_n) < self.arrival:
            self.in_move = False  # the rotor has reached the goal's PRA angle: regulation from here on
        if self.slip is not None:
            # During a new goal's large PRA move PBKS keeps θ_d a few degrees ahead of a rotor that has
            # just broken free: releasing the stiction torque for θ_d there lets the rotor stick again
            # (kinetic friction unbalanced) while k_min advances the arm. Until it first arrives, the
            # release looks at the move's end θ_g instead: it acts on a breakaway about to pass the goal.
            e_slip = (theta_d if theta_g is None else theta_g) - theta_n if self.in_move else e_rot
            self.p_pra = self.slip.apply(self.p_pra, theta_n, e_slip, status)
        dP_rot = self.pid.scalar(e_rot)  # Eq. (13)
        pra_cmd = allocate_pra(self.p_pra[0], self.p_pra[1], dP_rot, self.pra)  # Eq. (14)
        self.p_pra = np.array([pra_cmd.p_r, pra_cmd.p_l])
        clipped = pra_cmd.clipped
        ff = 0.0
        if self.rate is not None and self.moving_goal:
            # friction in the direction the rotor is expected to move: the moving goal's ...
            ff += self.rate.differential(moving, self.pra)
        if self.friction is not None:
            # ... or, as the goal stops, the error's (breaks stiction for small e)
            ff += (1.0 - abs(moving)) * self.friction.differential(e_rot, self.pra)
        kick = self.kick.differential(e_rot, theta_n, self.pra) if self.kick is not None else None
        if kick is not None:
            # stuck far from θ_d: at least the breakaway torque in the error's direction is sent,
            # whatever the PID state holds (the sliding estimates are dropped for this cycle)
            state = self.p_pra[0] - self.p_pra[1]
            ff = kick - state if np.sign(kick) * state < abs(kick) else 0.0
            status.fallbacks.append("pra_breakaway_kick")
        if self.friction is not None or self.rate is not None or self.kick is not None:
            # on top of the PID state (not integrated)
            sent = allocate_pra(pra_cmd.p_r, pra_cmd.p_l, ff, self.pra)
            self.p_pra_cmd = np.array([sent.p_r, sent.p_l])
            clipped = clipped or sent.clipped
        else:
            self.p_pra_cmd = self.p_pra.copy()
        status.pra_clipped = clipped
        return theta_d
