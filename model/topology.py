"""Where every neuron and synapse of the fully grown network lives (Fig. 1).

The same index layout is used by the float reference, the golden model and the hardware's
memories. A *synapse terminal* is the Tsodyks-Markram state (x, y, z, U1) of one synapse class
on one presynaptic axon: every synapse of that class driven by that neuron sees the same spike
train, so it has the same kinetics and is computed once; a connection adds the terminal's
y * ASE to its postsynaptic neuron. Unconnected neurons never fire, so their terminals stay at
rest until the neuron is grown.
"""

from __future__ import annotations

import numpy as np

from .params import SYNAPSE_CLASS_NAMES

CLS = {name: i for i, name in enumerate(SYNAPSE_CLASS_NAMES)}

# Receptors (Figs. 2, 4, 6, 11)
RECEPTORS = ("front", "left", "right", "orient", "decision")
R_FRONT, R_LEFT, R_RIGHT, R_ORIENT, R_DECISION = range(5)

# ---- neurons -------------------------------------------------------------------------------
L1_NAMES = "DEABCFGHIJK"          # Sec. III-A: D,E front; A,B,C left; F,G,H right; I,J,K orient
DECISION_NAMES = "LM"             # Sec. III-D
N_L2, N_L3 = 6, 18                # per side: 2 front x 3 side pairs; 3 orientations x 6 L2
N_L1 = 11
DEC_BASE = 11                     # L, M
L2_BASE = (13, 19)                # left, right cluster
L3_BASE = (25, 43)
L4_BASE = (61, 79)
L5_BASE = 97                      # forward, left turn, right turn
N_NEURONS = 100
L5_NAMES = ("forward", "left", "right")

# L1 neuron -> (receptor, synapse class)
L1_WIRING = (
    (R_FRONT, "front_near"), (R_FRONT, "front_far"),
    (R_LEFT, "side_near"), (R_LEFT, "side_mid"), (R_LEFT, "side_far"),
    (R_RIGHT, "side_near"), (R_RIGHT, "side_mid"), (R_RIGHT, "side_far"),
    (R_ORIENT, "side_near"), (R_ORIENT, "side_mid"), (R_ORIENT, "side_far"),
)
FRONT_NEURONS = (0, 1)
SIDE_NEURONS = ((2, 3, 4), (5, 6, 7))   # left, right
ORIENT_NEURONS = (8, 9, 10)
# the paper's letters of each layer-1 class, in code order: "DE", ("ABC", "FGH"), "IJK"
FRONT_LETTERS = "".join(L1_NAMES[n] for n in FRONT_NEURONS)
SIDE_LETTERS = tuple("".join(L1_NAMES[n] for n in side) for side in SIDE_NEURONS)
ORIENT_LETTERS = "".join(L1_NAMES[n] for n in ORIENT_NEURONS)

# ---- synapse terminals -----------------------------------------------------------------------
T_L1 = 0          # 11: receptor -> L1 neuron k
T_DEC = 11        # 2: decision receptor -> L, M
T_L2 = 13         # 8: from D, E, A, B, C, F, G, H (layer-2 class)
T_L3_ORIENT = 21  # 3: from I, J, K (layer-3 class)
T_L3_L2 = 24      # 12: from each L2 neuron (layer-3 class)
T_L4 = 36         # 36: from each L3 neuron (layer-4 class)
T_GATE = 72       # 2: from L, M (decision_gate class)
T_L5 = 74         # 36: from each L4 neuron (layer-5 class)
N_TERMINALS = 110

# ---- clusters for the activity detector -------------------------------------------------------
CLUSTERS = (
    ("front", 0, 2), ("left", 2, 3), ("right", 5, 3), ("orient", 8, 3), ("decision", 11, 2),
    ("l2_left", 13, 6), ("l2_right", 19, 6), ("l3_left", 25, 18), ("l3_right", 43, 18),
    ("l4_left", 61, 18), ("l4_right", 79, 18),
)
CLUSTER_BASE = tuple(base for _, base, _ in CLUSTERS)   # numeric copies for compiled code
CLUSTER_SIZE = tuple(size for _, _, size in CLUSTERS)
C_FRONT, C_LEFT, C_RIGHT, C_ORIENT, C_DECISION = range(5)
C_L2 = (5, 6)
C_L3 = (7, 8)
C_L4 = (9, 10)
N_CLUSTERS = len(CLUSTERS)
L1_CLUSTERS = (C_FRONT, C_LEFT, C_RIGHT, C_ORIENT)

N_L4 = 2 * N_L3  # layer-4 neurons, one beside each layer-3 neuron


def static_tables() -> dict[str, np.ndarray]:
    """Fixed wiring: terminal sources and classes, neuron clusters; the grown wiring starts empty.

    Terminal source: -1 - receptor for receptor-driven terminals, else the presynaptic neuron."""
    t_src = np.full(N_TERMINALS, -99, np.int64)
    t_cls = np.full(N_TERMINALS, -1, np.int64)
    for k, (rec, cls) in enumerate(L1_WIRING):
        t_src[T_L1 + k], t_cls[T_L1 + k] = -1 - rec, CLS[cls]
    for j, cls in enumerate(("decision_left", "decision_right")):
        t_src[T_DEC + j], t_cls[T_DEC + j] = -1 - R_DECISION, CLS[cls]
    for j, n in enumerate(FRONT_NEURONS + SIDE_NEURONS[0] + SIDE_NEURONS[1]):
        t_src[T_L2 + j], t_cls[T_L2 + j] = n, CLS["layer2"]
    for j, n in enumerate(ORIENT_NEURONS):
        t_src[T_L3_ORIENT + j], t_cls[T_L3_ORIENT + j] = n, CLS["layer3"]
    for j in range(2 * N_L2):
        t_src[T_L3_L2 + j], t_cls[T_L3_L2 + j] = L2_BASE[0] + j, CLS["layer3"]
    for j in range(N_L4):
        t_src[T_L4 + j], t_cls[T_L4 + j] = L3_BASE[0] + j, CLS["layer4"]
        t_src[T_L5 + j], t_cls[T_L5 + j] = L4_BASE[0] + j, CLS["layer5"]
    for j in range(2):
        t_src[T_GATE + j], t_cls[T_GATE + j] = DEC_BASE + j, CLS["decision_gate"]
    assert (t_cls >= 0).all()

    n_cluster = np.full(N_NEURONS, -1, np.int64)
    for c, (_, base, size) in enumerate(CLUSTERS):
        n_cluster[base:base + size] = c
    # Neuron class = the class whose ASE normalises its membrane (see model.fixed)
    n_cls = np.full(N_NEURONS, -1, np.int64)
    for k, (_, cls) in enumerate(L1_WIRING):
        n_cls[k] = CLS[cls]
    n_cls[DEC_BASE], n_cls[DEC_BASE + 1] = CLS["decision_left"], CLS["decision_right"]
    n_cls[L2_BASE[0]:L3_BASE[0]] = CLS["layer2"]
    n_cls[L3_BASE[0]:L4_BASE[0]] = CLS["layer3"]
    n_cls[L4_BASE[0]:L5_BASE] = CLS["layer4"]
    n_cls[L5_BASE:] = CLS["layer5"]
    # Inputs of L1 and decision neurons are fixed; L2-L4 inputs are grown
    n_in = np.full((N_NEURONS, 2), -1, np.int64)
    for k in range(N_L1):
        n_in[k, 0] = T_L1 + k
    n_in[DEC_BASE, 0], n_in[DEC_BASE + 1, 0] = T_DEC, T_DEC + 1
    return dict(t_src=t_src, t_cls=t_cls, n_cluster=n_cluster, n_cls=n_cls, n_in=n_in)


def l2_terminal_of(l1_neuron: int) -> int:
    """The layer-2-class terminal driven by a front or side L1 neuron."""
    order = FRONT_NEURONS + SIDE_NEURONS[0] + SIDE_NEURONS[1]
    return T_L2 + order.index(l1_neuron)
