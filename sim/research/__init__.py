"""The experiments and studies of the controller's behaviour: ``experiments`` the paper's
sequence, ``evaluate`` a setting over seeds and ``report`` its report, ``departures`` where the
defaults depart from the paper, ``ablate`` each departure restored alone, ``noise_sweep`` the
defaults at several sensor-noise scales, ``search`` an Optuna search, ``perception`` and
``step_response`` how faithfully and how fast the layers name the situation, ``collisions``
where a run's collisions come from, ``wall_end`` what the turn round exp1 and exp2's middle wall
costs."""
