"""The convex navigation program and its solve paths.

==================  ===============================================================
module              holds
==================  ===============================================================
``problem``         :class:`NavigationProblem` built from a model and a scene, its
                    frozen result :class:`NavigationSolution`
``solve``           the solve paths (conic, cvxpy, policy iteration): ``solve``,
                    ``minimum_gamma`` (the smallest feasible gamma), ``solve_checked``
``cvxpy_form``      the program written in cvxpy, and its term-by-term oracle
``discretisation``  what the unknowns are and how the program's vectors are weighted
``conic``           the program in Clarabel's conic form, assembled in scipy.sparse
``budget``          the traversability budget (none, gamma, factor over the smallest)
``gamma_row``       what the gamma row charges: b per unit time, or per distance
``chain_mdp``       the chain's program as an MDP: actions, rates, best action per centre
``mdp``             policy iteration and the search for the gamma row's multiplier
``mdp_car``         the Dubins car's MDP: curvature cone, no-approach rows, lost mass
``mdp_losses``      loss budgets (collision, exit) by the search for their multipliers
``mdp_graph``       the MDP's move graph: reachability of the sink, spilled moves
``mdp_warm``        warm starts of policy iteration from an earlier solve
``soundness``       the lower bound ``T(x0) / v_max`` every solve is checked against
==================  ===============================================================

Knows nothing of which caller asked (CLI, library or workflow).
"""
