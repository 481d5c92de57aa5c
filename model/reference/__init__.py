"""The float reference: the paper's equations in double precision and physical units
(ms, mV, nA, MOhm), on the same discrete blocks as the golden model (`model.blocks`)."""

from types import SimpleNamespace

from . import neuron, receptors, synapse, td

# columns of the per-class constant table handed to synapse.step and neuron.step
CLASS_COLUMNS = ("tau_rec", "tau_in", "tau_facil", "facil", "use", "ase")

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
