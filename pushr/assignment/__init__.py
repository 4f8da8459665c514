"""Task assignment, the first layer of PuSHR: which robot pushes which blocks, in which order.

:func:`pushr.assignment.solve.assign` runs ECBS-TA on a coarse grid of the
workspace (or the baselines' "manual" median assignment, or exhaustive search);
see :mod:`pushr.assignment.solve`.
"""
