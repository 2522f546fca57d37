"""Contract tests every operator backend must pass (pfnav.learning.backends, pfnav.learning.flow_terms).

Each registered backend (and each Galerkin form) is fitted on the same small data set of a
single integrator, and its model is checked against what the program relies on: the
protocol's shapes, mass conserved up to the accounted outflow, non-negative rates where the
backend claims them, a first moment that matches the learned velocity, and a save/load
round trip through the registry.
"""

import numpy as np
import pytest

from pfnav.errors import InputError
from pfnav.learning.backends import BACKENDS, estimator_from_config, load_model, make_estimator
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.flow_terms import SIGNED, OperatorModel
from pfnav.world.dynamics import LinearSystem, SingleIntegrator, generate_snapshots
from pfnav.world.sets import Box

DOMAIN = Box([-3, -3], [3, 3])
SHAPE = (8, 8)
#: (backend, options): every registered backend, the Galerkin ones in both forms
CASES = [
    ("edmd", {}),
    ("ansdmd", {}),
    ("ansdmd", {"form": "coefficient"}),
    ("nsdmd", {}),
    ("upwind", {}),
]
#: backends that promise mass conservation up to the accounted outflow (EDMD promises none)
CONSERVING = {"ansdmd", "nsdmd", "upwind"}


def test_every_registered_backend_is_under_contract():
    assert {name for name, _ in CASES} == set(BACKENDS)


@pytest.fixture(scope="module")
def data():
    # a drift (a slow rotation) so that M0 is not round-off and the flows differ
    dyn = LinearSystem([[0.0, -0.3], [0.3, 0.0]], np.eye(2))
    return generate_snapshots(dyn, DOMAIN, 8000, 0.01, seed=3)


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[0]}{c[1].get('form', '')}")
def fitted(request, data):
    name, options = request.param
    basis = GaussianRBFGrid(DOMAIN, SHAPE)
    est = make_estimator(name, basis, **options)
    return name, basis, est.fit(data).fetch_model()


def interior(basis, layers=2):
    c = basis.centres
    d = basis.spacing
    lo, hi = basis.domain.lower, basis.domain.upper
    return np.all((c > lo + layers * d - 1e-9) & (c < hi - layers * d + 1e-9), axis=1)


def test_model_satisfies_the_protocol(fitted):
    name, basis, model = fitted
    assert isinstance(model, OperatorModel)
    assert model.method == name and model.n_basis == basis.size and model.n_controls == 2
    terms = model.flow_terms()
    p = basis.size
    assert terms.drift.shape == (p, p) and terms.drift_outflow.shape == (p,)
    assert terms.velocities.shape == (3, p, 2)
    assert {bl.control for bl in terms.blocks} == {0, 1}
    for bl in terms.blocks:
        assert bl.generator.shape == (p, p) and bl.outflow.shape == (p,)
        assert np.all(bl.outflow >= 0)
    # forward-only drops the backward flux of a split backend, never a signed one
    fwd = model.flow_terms(forward_only=(0,))
    assert all(not (bl.control == 0 and bl.sign < 0) for bl in fwd.blocks)
    assert any(bl.control == 0 for bl in fwd.blocks)


def test_mass_is_conserved_up_to_the_accounted_outflow(fitted):
    name, basis, model = fitted
    if name not in CONSERVING:
        pytest.skip("EDMD imposes no structure; its Markov residual is reported instead")
    mu = model.mass_weights()
    terms = model.flow_terms()
    gens = [(terms.drift, terms.drift_outflow)] + [(b.generator, b.outflow) for b in terms.blocks]
    for gen, outflow in gens:
        scale = np.abs(gen).max()
        # Galerkin: the row-normalisation's conserved weights; the chain: masses, with what
        # crosses a face counted as outflow
        assert np.allclose(mu @ gen, -outflow, atol=1e-8 * scale)


def test_rates_are_non_negative_where_the_backend_claims_it(fitted):
    name, basis, model = fitted
    terms = model.flow_terms()
    gens = [terms.drift] + [bl.generator for bl in terms.blocks]
    off = min((g - np.diag(g.diagonal())).min() for g in (m.toarray() for m in gens))
    if name == "upwind":  # Metzler: mass only moves to neighbours, at non-negative rates
        assert off >= 0
        assert all(bl.sign != SIGNED for bl in terms.blocks)
    elif name == "nsdmd":  # a non-negative Markov matrix per flow
        assert model.pf.min() >= -1e-10
    else:  # A-NSDMD / EDMD: the central-difference structure the program can exploit
        assert off < 0
    assert model.diagnostics["min_offdiagonal"] == pytest.approx(min(off, 0.0), abs=1e-9)


def test_first_moment_matches_the_learned_velocity(fitted):
    """sum_l M[l, k] (c_l - c_k) is the velocity the generator moves mass at k with."""
    name, basis, model = fitted
    terms = model.flow_terms()
    c = basis.centres
    inner = interior(basis)
    mu = model.mass_weights()

    def first_moment(gen):
        g = gen.toarray() * mu[:, None] / mu[None, :]  # weights that make columns masses
        return np.einsum("lk,lkn->kn", g, c[:, None, :] - c[None, :, :])

    vel = terms.velocities
    flows = {0: first_moment(terms.drift)}
    for j in range(model.n_controls):
        blocks = [bl for bl in terms.blocks if bl.control == j]
        # the velocity of u_j = +1: the signed block, or the chain's forward block
        fwd = [bl for bl in blocks if bl.sign in (SIGNED, 1)][0]
        flows[j + 1] = flows[0] + first_moment(fwd.generator)
    # relative to the largest speed: exact for the chain; measured 0.02-0.07 for EDMD /
    # A-NSDMD (both forms) and 0.30 for NSDMD, whose fit is biased (it is diffusive, Table I)
    tol = {"upwind": 1e-9, "nsdmd": 0.35}.get(name, 0.1)
    for j, moment in flows.items():
        err = np.abs(moment[inner] - vel[j][inner]).max()
        assert err <= tol * max(1.0, np.abs(vel[j][inner]).max()), (j, err)


def test_save_load_round_trip_through_the_registry(fitted, tmp_path):
    name, basis, model = fitted
    path = tmp_path / f"{name}.npz"
    model.save(path)
    back = load_model(path)
    assert type(back) is type(model) and back.method == model.method
    assert back.discretisation == model.discretisation
    a, b = model.flow_terms(), back.flow_terms()
    assert (a.drift != b.drift).nnz == 0
    assert np.array_equal(a.velocities, b.velocities)
    for x, y in zip(a.blocks, b.blocks, strict=True):
        assert x.key == y.key and (x.generator != y.generator).nnz == 0
        assert np.array_equal(x.outflow, y.outflow)
    assert np.array_equal(model.mass_weights(), back.mass_weights())


def test_coefficient_form_differs_from_the_moment_form(data):
    """G^-1 U^T G is not U^T: the two forms are different operators on the same fit."""
    basis = GaussianRBFGrid(DOMAIN, SHAPE)
    mom = make_estimator("ansdmd", basis).fit(data).fetch_model()
    coef = make_estimator("ansdmd", basis, form="coefficient").fit(data).fetch_model()
    a, b = mom.generators[1].toarray(), coef.generators[1].toarray()
    assert np.linalg.norm(a - b) > 0.05 * np.linalg.norm(a)
    # the coefficient form conserves G 1 instead of 1
    assert not np.allclose(coef.mass_weights(), 1.0)


def test_registry_names_bad_settings(tmp_path):
    basis = GaussianRBFGrid(DOMAIN, SHAPE)
    with pytest.raises(InputError, match=r"operators.method='koopman'; expected one of"):
        estimator_from_config({"method": "koopman"}, basis)
    with pytest.raises(InputError, match=r"operators.stencil is not a setting of .*'ansdmd'"):
        estimator_from_config({"method": "ansdmd", "stencil": "axis"}, basis)
    with pytest.raises(InputError, match=r"form='spectral'"):
        make_estimator("ansdmd", basis, form="spectral").fit(
            generate_snapshots(SingleIntegrator(), DOMAIN, 500, 0.01, seed=0)
        )
    np.savez(tmp_path / "other.npz", x=np.zeros(2))
    with pytest.raises(InputError, match="no operator model"):
        load_model(tmp_path / "other.npz")
