"""Closing the loop: feedback laws, the closed-loop simulation, and a path follower.

==============  ===================================================================
module          holds
==============  ===================================================================
``feedback``    laws ``u = k(x)`` read off a solution: density ratio, value look-ahead
``simulate``    vectorised RK4 closed loop with per-trajectory metrics and noise
``followers``   pure pursuit, the baseline that tracks one planned path
==============  ===================================================================

Knows nothing of the solver.
"""
