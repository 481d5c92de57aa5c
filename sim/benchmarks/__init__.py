"""Where a run's wall time goes: ``wall_time`` the simulator's per-step work and a run with each
backend asked for, ``rtl_wall_time`` a run with the Verilated RTL in the loop."""
