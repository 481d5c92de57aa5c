"""The parts of TD learning (10)-(14) that the golden model (`model.golden.td`) and the float
reference (`model.reference.td`) do alike: what is kept between epochs, the value V(St) of (14)
(the same operations on either kind of number) and the decisions on the learned ASEs. The
rewards and the steps of (10)-(11) are each arithmetic's own."""

from numba import njit


@njit(inline="always")
def ase_init(C):
    return C.ase_init


@njit(inline="always")
def begin(S, j, m, r, C):
    """A movement's state before its first epoch: r(S0) and V(S0) = C.v0 (14)."""
    S.r_prev[j, m] = r
    S.v_prev[j, m] = C.v0


@njit(inline="always")
def value(S, j, m, t, r, C):
    """V(St) at the end of epoch t = 1..3 (14), from this epoch's and the last epoch's reward."""
    return C.v_coef[t - 1][0] * r + C.v_coef[t - 1][1] * S.r_prev[j, m]


@njit(inline="always")
def keep(S, j, m, r, v, ase):
    """The epoch's ASE, reward and value, for the next epoch's update."""
    S.ase[j, m] = ase
    S.r_prev[j, m] = r
    S.v_prev[j, m] = v


@njit(inline="always")
def forward_cut(ase, C):
    """Whether the forward connection is cut: its ASE ended below its initial value."""
    return ase < C.ase_init


@njit(inline="always")
def turn_cut(a_left, a_right, C):
    """Which turn connections are cut (bit 0 left, bit 1 right): both if the ASEs differ by less
    than the small difference, else the weaker one."""
    if abs(a_left - a_right) < C.turn_small_difference:
        return 3
    return 1 if a_left < a_right else 2
