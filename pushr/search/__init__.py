"""Search algorithms written once against small domain interfaces.

- :mod:`.focal_astar`: A*-epsilon (focal search), the low level of ECBS;
- :mod:`.next_best_assignment`: assignments in order of increasing cost (Murty);
- :mod:`.ecbs`: CBS / ECBS / ECBS-TA over a forest of assignments.
"""
