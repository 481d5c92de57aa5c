"""The golden model: the bit-exact specification of the hardware, block by block.

Integers only (int64 in numba), in the formats of `model.fixed`. Each module mirrors one
hardware block of `hdl/`: receptors, synapse, neuron, td; the discrete blocks (activity,
selforg, learning protocol, motor) are shared with the float reference in `model.blocks`."""

from types import SimpleNamespace

from . import neuron, receptors, synapse, td

# columns of the per-class constant table handed to synapse.step and neuron.step
CLASS_COLUMNS = ("k_rec", "s_rec", "k_in", "s_in", "k_fac", "s_fac", "facil", "use", "theta", "reset")

ARITH = SimpleNamespace(
    class_columns=CLASS_COLUMNS,
    receptor_periods=receptors.periods,
    receptor_advance=receptors.advance,
    turn_regime=receptors.turn_regime,
    synapse_step=synapse.step,
    input_from_y=neuron.input_from_y,
    input_from_gate=neuron.input_from_gate,
    input_l5=neuron.input_l5,
    zero_input=neuron.zero_input,
    membrane_step=neuron.step,
    td_start=td.start,
    td_epoch=td.epoch,
    forward_cut=td.forward_cut,
    turn_cut=td.turn_cut,
    ase_init=td.ase_init,
)
