"""Receptor logic that is the same in every model: the phase accumulator that times a spike
train, the orientation of (8), the sonar index value of (13) / Fig. 15 and the distance regime
of the turn reward. Times and distances come in each model's own units (C.phase_step per tick,
C.turn_near / C.turn_far against the frame's distances)."""

from numba import njit

ORIENT_FRONT, ORIENT_SIDE, ORIENT_BACK = 0, 1, 2
TURN_VALUE_MAX = 7     # (13): the value of the ideal closest sonar


@njit(inline="always")
def sonar_position(sonar, follow):
    """Signed ring position of a sonar from the wall-follow side pair (Fig. 17).

    0 for the two side sonars (0 and 15 when following on the left, 7 and 8 on the right),
    +k for the k-th sonar toward the front, -k toward the back (-7..+7)."""
    if follow == 0:
        return sonar if sonar <= 7 else sonar - 15
    return 7 - sonar if sonar <= 7 else 8 - sonar


@njit(inline="always")
def orientation(sonar, follow):
    """(8): front (facing the wall), wall-follow side (alongside) or back (facing away)."""
    p = sonar_position(sonar, follow)
    if p > 0:
        return ORIENT_FRONT
    if p == 0:
        return ORIENT_SIDE
    return ORIENT_BACK


@njit(inline="always")
def turn_value(sonar, follow, regime, toward, away):
    """(13) / Fig. 15: 7 when the closest sonar is the ideal one, one less per sonar between.

    regime: -1 too close (ideal: facing away, ``away`` sonars behind the side pair), 0 at the
    target distance (ideal: alongside, the side pair), +1 too far (ideal: facing toward the
    wall, ``toward`` sonars ahead of it)."""
    ideal = toward if regime > 0 else -away if regime < 0 else 0
    d = sonar_position(sonar, follow) - ideal
    if d < 0:
        d = -d
    return TURN_VALUE_MAX - d if d < TURN_VALUE_MAX else 0


@njit(inline="always")
def advance(phase, r, period, C):
    """One tick of receptor r: spike when the time since its last spike reaches the period
    (within C.phase_eps: the float model's accumulated rounding) and subtract the period; if the
    remainder is still a whole period (the period shrank by more than half), restart from 0."""
    ph = phase[r] + C.phase_step
    spike = 0
    if ph >= period - C.phase_eps:
        spike = 1
        ph -= period
        if ph >= period:
            ph = 0 * ph
    phase[r] = ph
    return spike


@njit(inline="always")
def turn_regime(frame, C):
    """Distance regime of the turn reward: min(d_side, d_front) against turn_near_m / turn_far_m;
    frame = [d_left, d_front, d_right, sonar, follow]."""
    d = frame[0] if frame[4] == 0 else frame[2]
    if frame[1] < d:
        d = frame[1]
    if d < C.turn_near:
        return -1
    if d > C.turn_far:
        return 1
    return 0
