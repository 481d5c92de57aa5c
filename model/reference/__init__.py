"""The float reference: the paper's equations in double precision and physical units
(ms, mV, nA, MOhm), on the same discrete blocks as the golden model (`model.blocks`)."""

from ..arith import arithmetic
from . import neuron, receptors, synapse, td

# columns of the per-class constant table handed to synapse.step and neuron.step
CLASS_COLUMNS = ("tau_rec", "tau_in", "tau_facil", "facil", "use", "ase")

ARITH = arithmetic(receptors=receptors, synapse=synapse, neuron=neuron, td=td,
                   class_columns=CLASS_COLUMNS)
