"""Learning the dynamics of densities from data: basis, transitions, operators, the chain.

====================  =================================================================
module                holds
====================  =================================================================
``basis``             Gaussian RBFs on a grid of centres, evaluated sparsely
``data``              transitions ``(x, u, x')``: designed snapshots, logged drives, coverage
``velocities``        the sampled flows' velocities at the centres
``diffusion``         the diffusion generator of process noise on the centres
``operators``         EDMD / A-NSDMD estimators -> P-F matrices and generators
``nsdmd``             exact NSDMD (positivity and the Markov property imposed), fast
``nsdmd_reference``   the same problem in cvxpy: the tests' oracle
``simplex``           rows projected onto the probability simplex (NSDMD's constraint set)
``quality``           quality figures of P-F matrices: signs, Markov residual, fit, prediction
``markov``            the upwind Markov chain learned from the velocities
``logged_chain``      the chain from logged drives: coverage, unknown centres kept out
``flow_terms``        the interface every backend's model gives the program
``backends``          the registry ``operators.method`` -> estimator and model
====================  =================================================================

Knows nothing of the program's constraints.
"""
