"""Online estimation of the state and the ten mass properties (thesis Chapter 5).

- :mod:`lab.estimation.parameters`: the estimator's coordinates of the mass properties;
- :mod:`lab.estimation.ukf`: the compiled unscented Kalman filter on the augmented model;
- :mod:`lab.estimation.estimator`: its settings, the estimator a flight or a controller
  feeds with sensor samples, and what it reports.

``docs/estimation.md`` is the design.
"""
