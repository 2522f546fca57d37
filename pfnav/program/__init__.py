"""The convex navigation program and its solve paths.

==================  ===============================================================
module              holds
==================  ===============================================================
``problem``         :class:`NavigationProblem` built from a model and a scene (cvxpy,
                    Clarabel), :func:`solve`, :class:`NavigationSolution`, the smallest
                    feasible gamma
``discretisation``  what the unknowns are and how the program's vectors are weighted
``conic``           the program in Clarabel's conic form, assembled in scipy.sparse
``budget``          the traversability budget (none, gamma, factor over the smallest)
``mdp``             the chain's program as an MDP, solved by policy iteration
``mdp_car``         the Dubins car's MDP: curvature cone, no-approach rows, lost mass
``mdp_graph``       the MDP's move graph: reachability of the sink, spilled moves
``mdp_warm``        warm starts of policy iteration from an earlier solve
``soundness``       the lower bound ``T(x0) / v_max`` every solve is checked against
==================  ===============================================================

Knows nothing of which caller asked (CLI, library or workflow).
"""
