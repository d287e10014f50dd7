"""Calibrating the simulator from real trials (``sawyer-grasp calibrate``): the parameters and
their priors (:mod:`.params`), the surrogate likelihood fit (:mod:`.fit`, numpy and scipy only),
and the simulated design it is fitted on (:mod:`.design`)."""
