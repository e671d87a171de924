r"""The ways to compute a sliding velocity from half-spaces.

Every method reads unit rows :math:`\\hat A v \\ge \\hat b` (a
:class:`qpslide.HalfSpaces`) and the user's velocity, and returns a velocity:
:mod:`~qpslide.methods.enumeration` (exact, R^2/R^3), :mod:`~qpslide.methods.qp`
(QP backends, any n, checked by :mod:`~qpslide.methods.certificate`),
:mod:`~qpslide.methods.paper` (the paper's literal rule) and
:mod:`~qpslide.methods.least_violation` (phase 1 for infeasible sets).
"""
