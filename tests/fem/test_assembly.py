import numpy as np
import pytest
import torch

from fem.assembly import Loads, Properties, assemble, element_system
from fem.mesh import Mesh, Segment
from fem.terms import ALL_TERMS, TERMS
from lvstab.errors import InputError
from tests.oracle import loop_assemble

from .beams import random_mesh, random_state


def rel_diff(a: torch.Tensor, b: np.ndarray) -> float:
    return float(np.abs(a.numpy() - b).max() / max(np.abs(b).max(), 1e-300))


@pytest.mark.parametrize(("p", "nose", "tail", "split"),
                         [(3, "free", "free", False), (5, "clamped", "free", False),
                          (8, "pinned", "pinned", False), (4, "free", "clamped", False),
                          (3, "free", "free", True), (6, "pinned", "free", True)])
def test_batched_equals_loop_with_every_term(rng, p, nose, tail, split):
    mesh = random_mesh(rng, p, nose, tail, split)
    props, loads, members = random_state(rng, mesh, batch=3)
    zeta = 0.02
    m = assemble(mesh, props, loads, zeta=zeta)
    for b, (pr, ld) in enumerate(members):
        M, C, K = loop_assemble(mesh, pr, ld, set(ALL_TERMS), zeta=zeta)
        assert rel_diff(m.M[b], M) < 1e-10
        assert rel_diff(m.C[b], C) < 1e-10
        assert rel_diff(m.K[b], K) < 1e-10


@pytest.mark.parametrize("name", ALL_TERMS)
def test_each_term_alone_matches_loop(rng, name):
    mesh = random_mesh(rng, 4)
    props, loads, members = random_state(rng, mesh, batch=1)
    on = {name, "M_T"}  # a mass matrix is always needed
    m = assemble(mesh, props, loads, terms=on, zeta=0.05, omega1=3.0)
    M, C, K = loop_assemble(mesh, *members[0], on, zeta=0.05, omega1=3.0)
    for got, want in ((m.M, M), (m.C, C), (m.K, K)):
        assert np.abs(got[0].numpy() - want).max() <= 1e-10 * max(np.abs(want).max(), 1.0)
    target = "C" if name == "C_s" else TERMS[name].matrix if name in TERMS else "K"
    assert np.abs({"M": M, "C": C, "K": K}[target]).max() > 0, "term has no effect"


def test_batch_members_are_independent(rng):
    mesh = random_mesh(rng, 3)
    props, loads, _ = random_state(rng, mesh, batch=4)
    together = assemble(mesh, props, loads)
    for b in range(4):
        def pick(t, b=b):
            return t[b : b + 1]

        alone = assemble(mesh, Properties(*(pick(getattr(props, n)) for n in
                                             ("EI", "rhoA", "rhoI", "rhoA_dot", "rhoI_dot"))),
                         Loads(*(pick(getattr(loads, n)) for n in
                                 ("speed", "acceleration", "dynamic_pressure", "thrust",
                                  "nose_force", "axial_force", "normal_force_slope"))))
        # the same element integrals in another batch: round-off of the contraction only
        torch.testing.assert_close(together.K[b : b + 1], alone.K, rtol=1e-13, atol=0)
        torch.testing.assert_close(together.C[b : b + 1], alone.C, rtol=1e-13, atol=0)


def test_elastic_stiffness_is_symmetric_psd_with_two_free_free_zero_modes(rng):
    mesh = random_mesh(rng, 5)
    props, _, _ = random_state(rng, mesh, batch=2)
    K = assemble(mesh, props, terms={"M_T", "K_E"}).K
    # symmetric by construction up to the round-off of sums of products (a few eps)
    torch.testing.assert_close(K, K.transpose(-1, -2), rtol=0, atol=1e-12 * float(K.abs().max()))
    eig = torch.linalg.eigvalsh(K)
    scale = float(eig.abs().max())
    assert bool((eig > -1e-10 * scale).all())
    assert (eig.abs() < 1e-10 * scale).sum(dim=1).tolist() == [2, 2]


@pytest.mark.parametrize(("nose", "tail", "zeros"), [("pinned", "free", 1), ("clamped", "free", 0),
                                                     ("pinned", "pinned", 0)])
def test_zero_modes_follow_the_boundary_conditions(rng, nose, tail, zeros):
    mesh = random_mesh(rng, 3, nose, tail)
    K = assemble(mesh, Properties.of_mesh(mesh), terms={"M_T", "K_E"}).K
    eig = torch.linalg.eigvalsh(K)
    assert int((eig.abs() < 1e-10 * float(eig.abs().max())).sum()) == zeros == mesh.n_rigid


def test_gyroscopic_terms_are_skew(rng):
    mesh = random_mesh(rng, 6)
    props, loads, _ = random_state(rng, mesh, batch=2)
    for name in ("C_1", "C_2"):
        C = assemble(mesh, props, loads, terms={"M_T", name}).C
        assert float(C.abs().max()) > 0
        torch.testing.assert_close(C, -C.transpose(-1, -2), rtol=0, atol=1e-14)


def test_scaling_laws(rng):
    """K_A, K_I scale with c^2, C_1, C_2 with c, K_w with P, M with rhoA, K_E with EI."""
    mesh = random_mesh(rng, 4)
    props, loads, _ = random_state(rng, mesh, batch=1)
    def part(name, **change):
        ld = Loads(**{**{n: getattr(loads, n) for n in ("speed", "acceleration", "dynamic_pressure",
                                                        "thrust", "nose_force", "axial_force",
                                                        "normal_force_slope")}, **change})
        m = assemble(mesh, props, ld, terms={"M_T", name})
        return {"C": m.C, "K": m.K}[TERMS[name].matrix]
    for name, power in (("K_A", 2), ("K_I", 2), ("C_1", 1), ("C_2", 1)):
        torch.testing.assert_close(part(name, speed=loads.speed * 3), 3**power * part(name))
    torch.testing.assert_close(part("K_w", axial_force=loads.axial_force * 2.5),
                               2.5 * part("K_w"))
    doubled = Properties(props.EI * 2, props.rhoA * 2, props.rhoI)
    base = assemble(mesh, props, terms={"M_T", "K_E"})
    twice = assemble(mesh, doubled, terms={"M_T", "K_E"})
    torch.testing.assert_close(twice.M, 2 * base.M)
    torch.testing.assert_close(twice.K, 2 * base.K)


def test_follower_forces_are_point_entries():
    mesh = Mesh((Segment(1.0, 4, 1.0, 1.0),), p=3)
    K = assemble(mesh, Properties.of_mesh(mesh), Loads(thrust=2.0, nose_force=0.5),
                 terms={"M_T", "K_nc1", "K_nc2"}).K[0]
    expected = torch.zeros_like(K)
    last = 2 * mesh.n_elem
    expected[last, last + 1] = 2.0
    expected[0, 1] = -0.5
    torch.testing.assert_close(K, expected)


def test_shape_errors_name_the_field(rng):
    mesh = random_mesh(rng, 3)
    bad = Properties(torch.ones(2, mesh.n_elem + 1), 1.0, 0.0)
    with pytest.raises(InputError, match=r"EI: expected `batch x n_elem`"):
        assemble(mesh, bad)
    with pytest.raises(InputError, match="speed: expected shape"):
        assemble(mesh, Properties.of_mesh(mesh, 2), Loads(speed=torch.ones(3)))
    with pytest.raises(InputError, match="terms: expected names among"):
        assemble(mesh, Properties.of_mesh(mesh), terms={"K_X"})


@pytest.mark.parametrize(("nose", "tail", "shared"), [("free", "free", True),
                                                      ("clamped", "pinned", False)])
def test_direct_modal_assembly_equals_projection(rng, nose, tail, shared):
    mesh = random_mesh(rng, 4, nose, tail)
    props, loads, _ = random_state(rng, mesh, batch=3)
    k = 7
    basis = torch.as_tensor(rng.normal(size=(mesh.ndof, k) if shared else (3, mesh.ndof, k)))
    full = assemble(mesh, props, loads, zeta=0.01)
    reduced = assemble(mesh, props, loads, zeta=0.01, basis=basis)
    for X, Xr in ((full.M, reduced.M), (full.C, reduced.C), (full.K, reduced.K)):
        expected = basis.transpose(-1, -2) @ X @ basis
        # the same sums in another order (element by element vs the global product)
        torch.testing.assert_close(Xr, expected, rtol=1e-11, atol=1e-11 * float(X.abs().max()))


@pytest.mark.parametrize(("nose", "tail"), [("free", "free"), ("clamped", "pinned")])
def test_element_system_products_equal_matrix_products(rng, nose, tail):
    mesh = random_mesh(rng, 5, nose, tail)
    props, loads, _ = random_state(rng, mesh, batch=2)
    system = element_system(mesh, props, loads, zeta=0.01)
    full = system.matrices()
    basis = torch.as_tensor(rng.normal(size=(mesh.ndof, 4)))
    test = torch.as_tensor(rng.normal(size=(mesh.ndof, 5)))
    y = torch.as_tensor(rng.normal(size=(2, 4, 3)) + 1j * rng.normal(size=(2, 4, 3)))
    z = torch.as_tensor(rng.normal(size=(2, 3)) + 1j * rng.normal(size=(2, 3))) * 10
    for transpose in (False, True):
        got = system.pencil(basis, y, z, test, transpose=transpose)
        for j in range(3):
            zj = z[:, j, None, None]
            P = zj**2 * full.M + zj * full.C + full.K
            P = P.transpose(-1, -2) if transpose else P
            expected = test.T.to(P.dtype) @ P @ (basis.to(P.dtype) @ y[:, :, j, None])
            scale = float(P.abs().max() * basis.abs().max() * test.abs().max())
            torch.testing.assert_close(got[:, :, j], expected[..., 0], rtol=1e-12,
                                       atol=1e-12 * scale)  # round-off of the products
    for basis in (torch.as_tensor(rng.normal(size=(mesh.ndof, 4))),
                  torch.as_tensor(rng.normal(size=(2, mesh.ndof, 4)))):
        diag = system.diagonal(basis)
        for X, d in ((full.M, diag.M), (full.C, diag.C), (full.K, diag.K)):
            expected = torch.diagonal(basis.transpose(-1, -2) @ X @ basis, dim1=-2, dim2=-1)
            torch.testing.assert_close(d, expected.expand_as(d), rtol=1e-11,
                                       atol=1e-11 * float(X.abs().max()))


def test_split_rule_integrates_a_coefficient_kinked_at_element_centres():
    """K_AR of one element with dCN = |x - L/2|: the split rule matches a brute-force
    midpoint integral (error O(h^2) ~ 1e-9 with 20000 cells, the kink on a cell
    boundary); a single Gauss rule across the kink does not."""
    from fem.elements import reference_basis

    L = 0.5
    xi = (np.arange(20000) + 0.5) / 20000
    scale = np.array([1, L, 1, L])
    N, dN = reference_basis(3, xi, 0) * scale, reference_basis(3, xi, 1) * scale / L
    brute = np.einsum("q,qi,qj->ij", np.abs(xi - 0.5) * L * L / xi.size, N, dN)
    for split, agrees in ((True, True), (False, False)):
        mesh = Mesh((Segment(L, 1, 1.0, 1.0),), p=3, split_quadrature=split)
        dCN = torch.as_tensor(np.abs(mesh.x_quad - L / 2))[None]
        K = assemble(mesh, Properties.of_mesh(mesh), Loads(dynamic_pressure=1.0,
                     normal_force_slope=dCN), terms={"M_T", "K_AR"}).K[0].numpy()
        error = np.abs(K - brute).max() / np.abs(brute).max()
        assert (error < 1e-7) == agrees, error


@pytest.mark.parametrize("node", [0, 2, None])
def test_interior_follower_and_negated_terms_match_the_loop(rng, node):
    """The consistent thrust split's follower at an inner node (or at the nose, node 0)
    and the reversed velocity terms, against the loop oracle's own implementation."""
    mesh = random_mesh(rng, 3)
    node = mesh.n_elem if node is None else node  # None: at the tail, beside the thrust
    props, loads, members = random_state(rng, mesh, batch=2)
    force = torch.as_tensor(rng.uniform(0.5, 2.0, 2))
    loads = Loads(**{**{n: getattr(loads, n) for n in (*Loads.SCALARS, "axial_force",
                                                       "normal_force_slope")},
                     "interior_follower": force, "interior_node": node})
    negated = {"C_1", "C_2", "K_a1", "K_a2"}
    m = assemble(mesh, props, loads, negated=negated)
    for b, (pr, ld) in enumerate(members):
        ld = {**ld, "f_i": float(force[b]), "node_i": node}
        M, C, K = loop_assemble(mesh, pr, ld, set(ALL_TERMS), negated=frozenset(negated))
        assert rel_diff(m.M[b], M) < 1e-10
        assert rel_diff(m.C[b], C) < 1e-10 and rel_diff(m.K[b], K) < 1e-10
    # the follower is the only change in K at row w(node), column w_x(node)
    plain = assemble(mesh, props, Loads(**{n: getattr(loads, n) for n in (
        *Loads.SCALARS[:-1], "axial_force", "normal_force_slope")}), negated=negated)
    row = list(mesh.free).index(2 * node)
    diff = (m.K - plain.K)[0]
    assert float(diff[row, row + 1]) == pytest.approx(float(force[0]), rel=1e-12)
    diff[row, row + 1] = 0
    assert float(diff.abs().max()) <= 1e-12 * float(plain.K.abs().max())


def test_bad_interior_node_is_an_input_error(rng):
    mesh = random_mesh(rng, 3)
    props, _, _ = random_state(rng, mesh, batch=1)
    with pytest.raises(InputError, match=r"interior_node: expected a node index in 0\.\."):
        assemble(mesh, props, Loads(interior_follower=1.0, interior_node=mesh.n_elem + 1))
