"""What an arithmetic (float reference or golden model) hands the shared tick kernel."""

from types import SimpleNamespace

# field of the arithmetic -> (the module it comes from, the function's name there)
ARITH_FUNCTIONS = {
    "receptor_periods": ("receptors", "periods"),
    "synapse_step": ("synapse", "step"),
    "input_from_y": ("neuron", "input_from_y"),
    "input_from_gate": ("neuron", "input_from_gate"),
    "input_l5": ("neuron", "input_l5"),
    "zero_input": ("neuron", "zero_input"),
    "membrane_step": ("neuron", "step"),
    "td_start": ("td", "start"),
    "td_epoch": ("td", "epoch"),
    "forward_cut": ("td", "forward_cut"),
    "turn_cut": ("td", "turn_cut"),
    "ase_init": ("td", "ase_init"),
}


def arithmetic(*, receptors, synapse, neuron, td, class_columns) -> SimpleNamespace:
    """The functions `model.kernel.make_kernel` calls (`ARITH_FUNCTIONS`), taken from one
    implementation's modules, and the columns of its per-class table."""
    modules = {"receptors": receptors, "synapse": synapse, "neuron": neuron, "td": td}
    return SimpleNamespace(class_columns=class_columns,
                           **{field: getattr(modules[module], name)
                              for field, (module, name) in ARITH_FUNCTIONS.items()})
