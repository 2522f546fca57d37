"""Planners pfnav is compared with, and the one metric they share.

===================  ==============================================================
module               holds
===================  ==============================================================
``grid_planners``    A* and Dijkstra on a traversability grid; its checked inputs
``fast_marching``    the eikonal travel time (scikit-fmm) and the planner descending it
``ompl_planners``    OMPL's RRT-Connect and BIT* for the Dubins car
``authors_variant``  the authors' public MATLAB code's variant of the program
``path_metrics``     the line integral of traversability along any path
===================  ==============================================================

Knows nothing of Perron-Frobenius operators.
"""
