"""Planners pfnav is compared with, and the one metric they share.

===================  ==============================================================
module               holds
===================  ==============================================================
``grid_planners``    A*, Dijkstra and fast marching on a traversability grid
``ompl_planners``    OMPL's RRT-Connect and BIT* for the Dubins car
``authors_variant``  the authors' public MATLAB code's variant of the program
``path_metrics``     the line integral of traversability along any path
===================  ==============================================================

Knows nothing of Perron-Frobenius operators.
"""
