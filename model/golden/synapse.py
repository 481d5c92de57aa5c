"""Synapse terminal update, fixed point: Tsodyks-Markram kinetics (4)-(6) with facilitation (7).

Explicit Euler over one 1-ms tick, every term from the state at the start of the tick; a spike
releases U1 x with U1 as it was before the spike's own facilitation increment (see
docs/model.md for why). z = 1 - x - y is not stored. The terms cannot leave their ranges:
rec <= z, y_in <= y and rel <= x, so 0 <= x + y <= 1 holds by construction."""

from numba import njit

from ..fixed import F_SYN, ONE

HALF = 1 << (F_SYN - 1)


@njit(inline="always")
def mulc(v, k, s):
    return (v * k + (1 << (s - 1))) >> s


@njit(inline="always")
def step(x, y, u, sp, c, K):
    """K: the per-class table of model.golden.CLASS_COLUMNS."""
    z = ONE - x - y
    rec = mulc(z, K[c, 0], K[c, 1])                # z / tau_rec        (4), (6)
    y_in = mulc(y, K[c, 2], K[c, 3])               # y / tau_in         (5), (6)
    facil = K[c, 6]
    u_eff = u if facil else K[c, 7]                # U1 replaces U_SE   (7)
    rel = 0
    fac = 0
    if sp:
        rel = (u_eff * x + HALF) >> F_SYN          # U1 x sp            (4), (5)
        if facil:
            fac = (K[c, 7] * (ONE - u) + HALF) >> F_SYN    # U_SE (1 - U1) sp   (7)
    u_dec = mulc(u, K[c, 4], K[c, 5]) if facil else 0     # U1 / tau_facil     (7)
    return x + rec - rel, y - y_in + rel, u - u_dec + fac
