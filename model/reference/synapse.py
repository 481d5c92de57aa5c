"""Synapse terminal update in float: (4)-(7), explicit Euler, dt = 1 ms; a spike releases
U1 x with U1 before its own facilitation increment (z = 1 - x - y)."""

from numba import njit


@njit(inline="always")
def step(x, y, u, sp, c, K):
    """K: the per-class table of model.reference.CLASS_COLUMNS."""
    z = 1.0 - x - y
    facil = K[c, 3] != 0.0
    u_eff = u if facil else K[c, 4]
    rel = u_eff * x if sp else 0.0                      # U1 x sp          (4), (5)
    fac = K[c, 4] * (1.0 - u) if (sp and facil) else 0.0   # U_SE (1 - U1) sp   (7)
    u_dec = u / K[c, 2] if facil else 0.0               # U1 / tau_facil   (7)
    return x + z / K[c, 0] - rel, y - y / K[c, 1] + rel, u - u_dec + fac
