"""The physics of a vessel, independent of any circuit: loss models and the continuous theory.

- :mod:`~lineanalog.physics.losses`: Poiseuille, Womersley and viscoelastic walls, per unit length;
- :mod:`~lineanalog.physics.bessel_ratio` (compiled) and :mod:`~lineanalog.physics.womersley_table` (its
  Chebyshev series): the Womersley function;
- :mod:`~lineanalog.physics.theory`: the paper's continuous theory (reference ODE solver, eqs. 1 and 12, and
  the closed forms: junctions eqs. 4–6, the step-wave law eqs. 7–10, the stream of reflections eqs. 13–21, the
  high- and low-frequency limits of Table I);
- :mod:`~lineanalog.physics.special`: sinh(x)/x and tanh(x)/x with their removable singularities.

May import :mod:`lineanalog.errors`, :mod:`lineanalog.compiled` and :mod:`lineanalog.model`.
"""
