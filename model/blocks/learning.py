"""The TD learning protocol of Sec. III-F (the arithmetic of (9)-(14) is passed in).

A layer-4 neuron connected to layer 5 learns its three movements one at a time, in the order
fixed for it at reset (`order`, `selforg.movement_orders`). A learning movement starts at one
of its output spikes, lasts up to three epochs (the paper's 1 s; ours 4 s,
LearningParams.epoch_ms), and runs one TD update (10)-(11) at the end of each; it is
interrupted after an epoch in which the active layer-1 neurons changed, and resumed at the
neuron's next output spike. At the end of the forward movement the forward connection is cut
if its ASE ended below its initial value; once both turns are learned the weaker one is cut,
or both if they differ by less than the "small difference". Only one movement is learned at a
time; while it runs, only its own connection transmits.

Episode state S.ep, by the names of `model.state.EP_FIELDS` (constants EP_*): running, l4 index,
movement, tick in epoch, changed, then the active layer-1 neurons (front, left, right, orient)
at the start of the epoch.

Variants (LearningParams; on by default except the turn epochs, all off in
`model.params.paper_protocol`; their state H is `model.state.new_hold`): the
turn movements' epochs last C.turn_epoch_ticks; an epoch in which the layer-4 winner of the
episode's cluster changed interrupts the episode (C.winner_interrupt); an episode starts only
once that winner has held for C.start_hold_ticks; the turn reward regime is latched when the
episode starts (C.regime_from_start); the turn reward regime is read from the active layer-1
neurons rather than the distances (C.regime_from_layer1); once the robot has been out of the
target distance for C.relearn_ticks with no episode running, the completed follow-side winner
is learned again (C.relearn_progress: the count starts again whenever the distance comes that
much nearer the target range than it has been since the count began); a turn epoch is scored
on the change of (13)'s value since its movement started or resumed, 6 + value now - value
then, clamped to 0..7 (C.turn_from_start); a learning forward whose frame's dfront is at or
below C.forward_stop ends on that tick, its epoch scored, the movement finished and cut, and
the latched forward cleared (0: off).

A vetoed learning movement (the frame's ``vetoed``: the host's safety layer did not drive the
last command, which while a movement is learned is that movement) is not scored: its epoch ends
on the vetoed tick with no TD update, the movement is finished and cut (it cannot be made
here), the other cut rules run on the ASE values as they are, and the latched movement is
cleared; a layer-4 winner may start its next movement in the same tick. Without a safety layer
no frame is vetoed.
"""

from numba import njit

from .. import topology as T
from ..state import EP_CHANGED, EP_L1, EP_L4, EP_MOVEMENT, EP_RUNNING, EP_TICK, HOLD_BEST
from . import motor
from .receptors import TURN_VALUE_MAX, turn_value
from .selforg import FORWARD, LEFT, PERMUTATIONS, RIGHT
HOLD_WINNER, HOLD_TICKS, HOLD_REGIME, HOLD_OUT, HOLD_VALUE = 0, 2, 4, 5, 6  # H[0:2], H[2:4], H[4:7]
TURN_KEPT = 6   # C.turn_from_start: the value of a turn that leaves the closest sonar where it was


@njit(inline="always")
def value_from_start(value, at_start):
    """C.turn_from_start: a turn epoch's value, TURN_KEPT + (13)'s value now - at the start,
    clamped to 0..TURN_VALUE_MAX."""
    return min(TURN_VALUE_MAX, max(0, TURN_KEPT + value - at_start))


@njit(inline="always")
def transmit_mask(S, mask):
    """Which layer 4 -> layer 5 connections (j, m) pass current this tick."""
    l5_conn, cut, complete, ep = S.l5_conn, S.cut, S.complete, S.ep
    for j in range(T.N_L4):
        for m in range(3):
            ok = l5_conn[j] != 0 and cut[j, m] == 0
            if ok and complete[j] == 0:
                ok = ep[EP_RUNNING] == 1 and ep[EP_L4] == j and ep[EP_MOVEMENT] == m
            mask[j, m] = ok


@njit(inline="always")
def _l1_changed(S):
    for i in range(4):
        if S.active[T.L1_CLUSTERS[i]] != S.ep[EP_L1 + i]:
            return True
    return False


@njit(inline="always")
def _mark_epoch_start(S):
    S.ep[EP_TICK] = 0
    S.ep[EP_CHANGED] = 0
    for i in range(4):
        S.ep[EP_L1 + i] = S.active[T.L1_CLUSTERS[i]]


@njit(inline="always")
def _finish(S, j, m, forward_cut, turn_cut, C):
    if m == FORWARD:
        if forward_cut(S.ase[j, FORWARD], C):
            S.cut[j, FORWARD] = 1
    elif S.epoch[j, LEFT] == C.epochs and S.epoch[j, RIGHT] == C.epochs:
        which = turn_cut(S.ase[j, LEFT], S.ase[j, RIGHT], C)  # bit 0 left, bit 1 right
        S.cut[j, LEFT] = which & 1
        S.cut[j, RIGHT] = (which >> 1) & 1
    done = 1
    for k in range(3):
        if S.epoch[j, k] < C.epochs:
            done = 0
    S.complete[j] = done


@njit(inline="always")
def _track_winners(S, H, C, follow, regime, frame):
    for side in range(2):
        w = S.active[T.C_L4[side]]
        if w != H[HOLD_WINNER + side]:
            H[HOLD_WINNER + side] = w
            H[HOLD_TICKS + side] = 0
        elif H[HOLD_TICKS + side] < C.start_hold_ticks:
            H[HOLD_TICKS + side] += 1
    # C.relearn_ticks: when the robot has been out of the target distance that long, with no
    # episode running, the follow-side winner, if completed, is learned again from there (ASE
    # back to the initial value, cuts cleared)
    if C.relearn_ticks == 0:
        return
    if regime == 0 or S.ep[EP_RUNNING]:
        H[HOLD_OUT] = 0
        return
    if C.relearn_progress > 0:
        # the count starts again whenever the distance comes relearn_progress nearer the
        # target range than at its best since the count began (H[HOLD_BEST], in mm)
        d = frame[0] if frame[4] == 0 else frame[2]
        if frame[1] < d:
            d = frame[1]
        away = int((d - C.turn_far if regime > 0 else C.turn_near - d) * C.progress_scale)
        if H[HOLD_OUT] == 0 or away < H[HOLD_BEST] - int(C.relearn_progress * C.progress_scale):
            H[HOLD_BEST] = away
            H[HOLD_OUT] = 0
    if H[HOLD_OUT] < C.relearn_ticks:
        H[HOLD_OUT] += 1
    w = H[HOLD_WINNER + follow]
    if w < 0:
        return
    j = w - T.L4_BASE[0]
    if S.complete[j] and H[HOLD_OUT] >= C.relearn_ticks:
        H[HOLD_OUT] = 0
        S.complete[j] = 0
        for m in range(3):
            S.ase[j, m] = C.ase_init
            S.epoch[j, m] = 0
            S.cut[j, m] = 0


@njit(inline="always")
def layer1_regime(S, follow, regime):
    """C.regime_from_layer1: the turn reward regime of the situation layer 1 names: too close
    (-1) with the front near (D) or the follow side near (A/F), too far (+1) with it far (C/H),
    the target distance (0) with it at the target (B/G); `regime` (the distances') while no
    follow-side neuron is active."""
    if S.active[T.C_FRONT] == T.FRONT_NEURONS[0]:
        return -1
    side = S.active[T.L1_CLUSTERS[1 + follow]]
    near, _, far = T.SIDE_NEURONS[follow]
    if side < 0:
        return regime
    if side == near:
        return -1
    if side == far:
        return 1
    return 0


@njit(inline="always")
def step(S, H, C, frame, sonar, follow, regime, vetoed, td_epoch, td_start, forward_cut,
         turn_cut):
    _track_winners(S, H, C, follow, regime, frame)
    if C.regime_from_layer1:
        regime_now = layer1_regime(S, follow, regime)
    else:
        regime_now = regime
    reg = H[HOLD_REGIME] if S.ep[EP_RUNNING] and C.regime_from_start else regime_now
    value_abs = turn_value(sonar, follow, reg, C.turn_ideal_toward, C.turn_ideal_away)
    value = value_abs
    if C.turn_from_start and S.ep[EP_RUNNING]:
        value = value_from_start(value_abs, H[HOLD_VALUE])
    if S.ep[EP_RUNNING]:
        j, m = S.ep[EP_L4], S.ep[EP_MOVEMENT]
        S.ep[EP_TICK] += 1
        if _l1_changed(S):
            S.ep[EP_CHANGED] = 1
        if C.winner_interrupt and S.active[T.C_L4[j // T.N_L3]] != T.L4_BASE[0] + j:
            S.ep[EP_CHANGED] = 1
        stop = m == FORWARD and C.forward_stop > 0 and frame[1] <= C.forward_stop
        if vetoed:
            S.epoch[j, m] = C.epochs            # not scored: finished, and cut
            _finish(S, j, m, forward_cut, turn_cut, C)
            S.cut[j, m] = 1
            S.ep[EP_RUNNING] = 0
            S.motor[0] = 0
        elif stop or S.ep[EP_TICK] == (C.epoch_ticks if m == FORWARD else C.turn_epoch_ticks):
            t = S.epoch[j, m] + 1
            r, delta = td_epoch(S, j, m, t, frame, value, C)
            S.epoch[j, m] = C.epochs if stop else t
            n = S.log_n[0]
            if n < S.log.shape[0]:
                S.log[n, 0] = S.clock[0]
                S.log[n, 1] = j
                S.log[n, 2] = m
                S.log[n, 3] = t
                S.log[n, 4] = S.ase[j, m]
                S.log[n, 5] = r
                S.log[n, 6] = delta
                S.log_n[0] = n + 1
            if stop or t == C.epochs:
                _finish(S, j, m, forward_cut, turn_cut, C)
                S.ep[EP_RUNNING] = 0
                if stop:            # C.forward_stop: it would have run into the wall
                    S.cut[j, FORWARD] = 1
                    S.motor[0] = 0    # and the latched forward does not go on
            elif S.ep[EP_CHANGED]:
                S.ep[EP_RUNNING] = 0       # interrupted: resumed at this neuron's next output spike
            else:
                _mark_epoch_start(S)
    if S.ep[EP_RUNNING] == 0:
        for side in range(2):
            n = S.active[T.C_L4[side]]
            if n < 0:
                continue
            j = n - T.L4_BASE[0]
            if S.spk_out[n] and S.l5_conn[j] and not S.complete[j] \
                    and H[HOLD_TICKS + side] >= C.start_hold_ticks:
                perm = PERMUTATIONS[S.order[j]]
                m = -1
                for k in range(3):
                    if m < 0 and S.epoch[j, perm[k]] < C.epochs:
                        m = perm[k]
                if S.epoch[j, m] == 0:
                    td_start(S, j, m, frame, TURN_KEPT if C.turn_from_start else value_abs, C)
                H[HOLD_REGIME] = regime_now
                if C.turn_from_start:
                    H[HOLD_VALUE] = value_abs
                S.ep[EP_RUNNING] = 1
                S.ep[EP_L4] = j
                S.ep[EP_MOVEMENT] = m
                _mark_epoch_start(S)
                S.motor[0] = 1 << m   # the movement persists after the episode (CPG)
                S.motor[1] = 0
                if C.persist_l1:
                    motor.arm(S, H)
                break
