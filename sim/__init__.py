"""Simulated Pioneer 3-DX for the SNN wall follower (Nichols et al. 2013, Secs. IV-V).

The simulator: `sim.world` the robot in its arena (numbers, pymunk body and walls, sensing,
safety limiter); ``loop`` the closed loop and ``run_experiment``, ``step`` its compiled step,
``probe`` what the controller is doing at a step, ``metrics`` a run's measures, ``wanted`` and
``perceived`` the situations in the paper's letters; `sim.output` a run's files, plots, page and
animation. `sim.backends` the controllers that are neither a model nor the RTL (an FPGA board,
the rule-based references). The tools: `sim.research` (the experiments, their evaluation and
studies of the controller), `sim.verification` (implementations against each other, the link
under corruption), `sim.benchmarks` (where a run's wall time goes). ``cli`` the command-line
checks the entry points share; ``python -m sim`` runs one experiment. See docs/simulator.md.
"""
