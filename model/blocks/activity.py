"""Activity detector: which neuron of each cluster is "active" (Sec. III).

Each neuron keeps a leaky spike counter, a <- a - ceil(a / 2^shift) + increment on a spike,
saturating; the active neuron of a cluster is the one with the largest counter (the highest
recent output frequency), lowest index on a tie, none while every counter is zero; with a
hysteresis h > 0 the incumbent stays active until another counter exceeds its own by h or more. Layer 4 is a
winner-take-all cluster: only its active neuron's spikes leave it (toward layer 5)."""

from numba import njit

from .. import topology as T


@njit(inline="always")
def update_trace(act, n, fired, C):
    a = act[n]
    a -= (a + (1 << C.act_shift) - 1) >> C.act_shift
    if fired:
        a += C.act_inc
        if a > C.act_max:
            a = C.act_max
    act[n] = a


@njit(inline="always")
def find_active(active, n_live, act, C):
    for c in range(T.N_CLUSTERS):
        base = T.CLUSTER_BASE[c]
        size = T.CLUSTER_SIZE[c]
        best = -1
        best_a = 0
        for n in range(base, base + size):
            if n_live[n] and act[n] > best_a:
                best_a = act[n]
                best = n
        inc = active[c]       # C.act_hysteresis: the incumbent stays unless clearly beaten
        if best != inc and inc >= 0 and act[inc] > 0 and best_a - act[inc] < C.act_hysteresis:
            best = inc
        active[c] = best


@njit(inline="always")
def gate_layer4(spk_out, active, spk):
    for side in range(2):
        winner = active[T.C_L4[side]]
        for n in range(T.L4_BASE[side], T.L4_BASE[side] + T.N_L3):
            spk_out[n] = spk[n] if n == winner else 0
