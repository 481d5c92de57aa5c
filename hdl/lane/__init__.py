"""The lane controller (`hdl.controller.Controller`) block by block, one module each: the
sequencer (`sequencer`), the memories and their clients' requests (`memories`), the three passes
(`l5_pass`, `neuron_pass`, `terminal_pass`), the activity detector (`activity`), the control
steps (`regime`, `reward`, `growth`, `td`, `episode`, `motor`) and the readback (`readback`);
`common` holds their shared widths and helpers. Each block's testbench against its golden
function is in tests/test_lane_blocks.py."""
