"""The world a vehicle plans in: its state box and discs, traversability, and dynamics.

================  =================================================================
module            holds
================  =================================================================
``sets``          :class:`Box` (the state domain) and :class:`Disc` (goal, obstacles);
                  :func:`initial_density`, :func:`sample_initial` (h0 on a union of discs)
``checks``        a task's points: finite, inside the extent, outside the obstacles
``noise``         process noise ``s(x)``: constant, or rising with the terrain's roughness
``terrain``       traversability maps ``b(x) >= 0``: Gaussian hills, gridded maps, walls;
                  the cell centres of a grid and the nearest one to a point
``dynamics``      control-affine vehicles (single integrator, Dubins car, linear) and
                  their snapshot data :func:`generate_snapshots`
================  =================================================================

Knows nothing of operators, programs or the workflow.
"""
