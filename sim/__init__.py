"""Simulated Pioneer 3-DX for the SNN wall follower (Nichols et al. 2013, Secs. IV-V).

``pioneer`` the robot's numbers; ``geometry`` wall segments and vectorised ray casting;
``clearance`` body-to-wall distance; ``laser``, ``sonar``, ``sensors`` the sensing;
``robot``, ``world`` the pymunk body and arena; ``arena`` the arena files (``arenas/*.json``);
``loop`` the closed loop and ``run_experiment``; ``metrics``, ``output``, ``plots`` the results;
``python -m sim`` runs one experiment, ``python -m sim.bench`` times one. See docs/simulator.md.
"""
