"""The a-posteriori certificate of the offline design (camt_mpc.design.certificate): the true
bounded-real matrix (41) block by block from its definition, the certificate's numbers per
vertex pair, the certification rule on both sides of its tolerance, and the state scaling
x = diag(S) xs. Written against the surviving mutants of ``mutmut`` (docs/testing.md)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.design.certificate import (
    ScaledModel,
    certificate41,
    condition41,
    default_state_scale,
    is_certified,
)
from camt_mpc.errors import ConfigError
from camt_mpc.settings import DEFAULT_TOLERANCES

N, M, NW, NY = 3, 1, 2, 2


def _mats(seed=0):
    rng = np.random.default_rng(seed)
    r = rng.normal
    X1 = r(size=(N, N))
    X2 = r(size=(N, N))
    return dict(A_i=r(size=(N, N)), A_j=r(size=(N, N)), B=r(size=(N, M)), E=r(size=(N, NW)),
                C=r(size=(NY, N)), F=r(size=(M, N)), L_j=r(size=(N, NY)),
                X1=X1 @ X1.T + np.eye(N), X2=X2 @ X2.T + np.eye(N), gamma=1.7)


def test_condition41_block_by_block():
    """W = [[He(A_cl X), E_cl, X C_cl'], [E_cl', -gamma^2 I, 0], [C_cl X, 0, -I]] with the
    closed loop of the estimate and the error (u = +F xhat, e = x - xhat)."""
    d = _mats()
    W = condition41(**d)
    assert W.shape == (2 * N + NW + NY,) * 2 and np.allclose(W, W.T)
    X = np.zeros((2 * N, 2 * N))
    X[:N, :N], X[N:, N:] = d["X1"], d["X2"]
    A_cl = np.zeros((2 * N, 2 * N))
    A_cl[:N, :N] = d["A_j"] + d["B"] @ d["F"]
    A_cl[:N, N:] = d["L_j"] @ d["C"]
    A_cl[N:, :N] = d["A_i"] - d["A_j"]
    A_cl[N:, N:] = d["A_i"] - d["L_j"] @ d["C"]
    E_cl = np.vstack([np.zeros((N, NW)), d["E"]])
    C_cl = np.hstack([d["C"], d["C"]])
    k, w = 2 * N, 2 * N + NW
    assert np.allclose(W[:k, :k], A_cl @ X + X @ A_cl.T)
    assert np.allclose(W[:k, k:w], E_cl)
    assert np.allclose(W[:k, w:], X @ C_cl.T)
    assert np.allclose(W[k:w, k:w], -d["gamma"] ** 2 * np.eye(NW))
    assert np.allclose(W[k:w, w:], 0.0)
    assert np.allclose(W[w:, w:], -np.eye(NY))


def _scaled(seed=1, p=2):
    rng = np.random.default_rng(seed)
    A = np.array([rng.normal(size=(N, N)) - 3 * np.eye(N) for _ in range(p)])
    C = rng.normal(size=(NY, N))
    return ScaledModel(np.ones(N), A, rng.normal(size=(N, M)), rng.normal(size=(N, NW)), C,
                       np.eye(NY), np.ones(NY), np.eye(N))


def test_certificate_numbers_per_vertex_pair():
    sc = _scaled()
    rng = np.random.default_rng(2)
    Ls = rng.normal(size=(sc.p, N, NY))
    Fs = rng.normal(size=(M, N))
    X1, X2 = np.diag([1.0, 2.0, 3.0]), np.diag([0.5, 4.0, 2.0])
    X1[0, 1] = 0.3          # not symmetric: the symmetric part counts
    cert, rel, x_min = certificate41(sc, Ls, Fs, X1, X2, 1.3)
    assert cert.shape == rel.shape == (sc.p, sc.p)
    for i in range(sc.p):
        for j in range(sc.p):
            ev = np.linalg.eigvalsh(condition41(sc.A[i], sc.A[j], sc.B, sc.E, sc.C, Fs, Ls[j],
                                                X1, X2, 1.3))
            assert cert[i, j] == pytest.approx(ev[-1], rel=1e-12)
            assert rel[i, j] == pytest.approx(ev[-1] / np.max(np.abs(ev)), rel=1e-12)
    sym = 0.5 * (X1 + X1.T)
    assert x_min == pytest.approx(min(np.linalg.eigvalsh(sym)[0], 0.5), rel=1e-12)
    X2b = np.diag([5.0, 6.0, 7.0])
    assert certificate41(sc, Ls, Fs, X1, X2b, 1.3)[2] == pytest.approx(
        np.linalg.eigvalsh(sym)[0], rel=1e-12)


def test_certified_only_strictly_below_the_tolerance_with_x_positive():
    tol = replace(DEFAULT_TOLERANCES, certify_tol=1e-3)
    cert = np.array([[-2e-3, -5.0], [-1.0, -0.1]])
    assert is_certified(cert, 1e-9, tol)
    assert not is_certified(cert, 0.0, tol)                 # X must be positive definite
    assert not is_certified(cert, -1.0, tol)
    edge = cert.copy()
    edge[1, 0] = -1e-3                                      # on the tolerance: not certified
    assert not is_certified(edge, 1.0, tol)
    nan = cert.copy()
    nan[0, 0] = np.nan
    assert not is_certified(nan, 1.0, tol)
    inf = cert.copy()
    inf[0, 0] = -np.inf
    assert not is_certified(inf, 1.0, tol)


def test_state_scaling_maps_both_ways(paper_model):
    S = np.array([2.0, 0.5, 4.0])
    sc = ScaledModel.build(paper_model, S)
    assert sc.p == len(paper_model.A_vertices) and sc.n == 3 and sc.ny == paper_model.C.shape[0]
    rng = np.random.default_rng(4)
    xs = rng.normal(size=3)
    x = S * xs
    for v in range(sc.p):                   # dx/dt = A x  <=>  dxs/dt = As xs
        assert np.allclose(S * (sc.A[v] @ xs), paper_model.A_vertices[v] @ x)
    assert np.allclose(S * (sc.B @ np.ones(sc.B.shape[1])), paper_model.B @ np.ones(sc.B.shape[1]))
    assert np.allclose(S * (sc.E @ np.ones(sc.E.shape[1])), paper_model.E @ np.ones(sc.E.shape[1]))
    assert np.allclose(sc.C @ xs, paper_model.C @ x)
    Fs = rng.normal(size=(1, 3))
    assert np.allclose(sc.F_phys(Fs) @ x, Fs @ xs)          # u = F x = Fs xs
    L = rng.normal(size=(sc.p, 3, sc.ny))
    assert np.allclose(sc.L_phys(sc.L_scaled(L)), L)
    assert np.allclose(sc.L_scaled(L)[0] * S[:, None], L[0])
    Xs = np.diag([1.0, 2.0, 3.0])
    assert np.allclose(sc.X_phys(Xs), np.diag(S) @ Xs @ np.diag(S))
    assert np.array_equal(ScaledModel.build(paper_model, None).S, default_state_scale(paper_model))


@pytest.mark.parametrize("bad", [[1.0, 2.0], [1.0, 0.0, 1.0], [1.0, -1.0, 1.0],
                                 [1.0, np.inf, 1.0], [np.nan, 1.0, 1.0]])
def test_a_bad_state_scale_is_a_config_error(paper_model, bad):
    with pytest.raises(ConfigError) as e:
        ScaledModel.build(paper_model, bad)
    assert e.value.field == "design.state_scale"
    assert e.value.allowed == "3 finite numbers > 0"
