"""The golden model: the bit-exact specification of the hardware, block by block.

Integers only (int64 in numba), in the formats of `model.fixed`. Each module mirrors one
hardware block of `hdl/`: receptors, synapse, neuron, td; the discrete blocks (activity,
selforg, learning protocol, motor) are shared with the float reference in `model.blocks`."""

from ..arith import arithmetic
from . import neuron, receptors, synapse, td

# columns of the per-class constant table handed to synapse.step and neuron.step
CLASS_COLUMNS = ("k_rec", "s_rec", "k_in", "s_in", "k_fac", "s_fac", "facil", "use", "theta", "reset")

ARITH = arithmetic(receptors=receptors, synapse=synapse, neuron=neuron, td=td,
                   class_columns=CLASS_COLUMNS)
