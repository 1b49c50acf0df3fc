"""FEM peer: scikit-fem solving the same plane-strain Lame problem as
nodes/examples/bench_fem.rs (r_i = 1, r_o = 2, inner u_r = u_i = 0.01 prescribed, outer free,
E = 3000 Pa) directly in 2D, on the same (n_phi, n_r) polar grids:
  * Q1 quadrilaterals (one quad per (phi, r) cell, the in-plane section of our two prisms);
  * P2 triangles (each cell split in two).
Our prism mesh has two node layers in z, so on the same grid it has 2x the free DOFs of Q1 and
about half those of P2. Error: max over mesh vertices |u_r - (A r + B/r)| / u_i.
Times: assembly (asm) and condense + solve (scipy spsolve, SuperLU), median of 3 after one
untimed warm-up.

usage: python fem_peers.py OUT   -> OUT/fem_peers.json
"""
import json
import os
import statistics
import sys
import time

import numpy as np

RI, RO, UI, E = 1.0, 2.0, 0.01, 3000.0
LEVELS = [(32, 4), (64, 8), (128, 16), (300, 50)]
REPEATS = 3


def exact(nu):
    a = UI / (RI + RO * RO / ((1.0 - 2.0 * nu) * RI))
    return a, a * RO * RO / (1.0 - 2.0 * nu)


def grid(n_phi, n_r):
    k, j = np.meshgrid(np.arange(n_r + 1), np.arange(n_phi), indexing="ij")
    r = RI + (RO - RI) * k.ravel() / n_r
    phi = 2 * np.pi * j.ravel() / n_phi
    p = np.vstack([r * np.cos(phi), r * np.sin(phi)])
    idx = lambda k, j: k * n_phi + j % n_phi  # noqa: E731
    kk, jj = np.meshgrid(np.arange(n_r), np.arange(n_phi), indexing="ij")
    kk, jj = kk.ravel(), jj.ravel()
    quads = np.vstack([idx(kk, jj), idx(kk + 1, jj), idx(kk + 1, jj + 1), idx(kk, jj + 1)])
    return p, quads


def solve_case(n_phi, n_r, nu, element):
    import skfem
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    p, quads = grid(n_phi, n_r)
    if element == "Q1":
        mesh, elem = skfem.MeshQuad(p, quads), skfem.ElementVector(skfem.ElementQuad1())
    else:
        tris = np.hstack([quads[[0, 1, 2]], quads[[0, 2, 3]]])
        mesh, elem = skfem.MeshTri(p, tris), skfem.ElementVector(skfem.ElementTriP2())
    lam, mu = lame_parameters(E, nu)  # 3D lambda: plane strain
    t_asm, t_solve, x, basis, K = [], [], None, None, None
    for _ in range(REPEATS + 1):  # the first run is an untimed warm-up
        t = time.perf_counter()
        basis = skfem.Basis(mesh, elem)
        K = skfem.asm(linear_elasticity(lam, mu), basis)
        t_asm.append(time.perf_counter() - t)
        t = time.perf_counter()
        u0 = basis.zeros()
        r_nodes = np.hypot(*mesh.p)
        inner = np.nonzero(r_nodes < RI + 1e-9)[0]
        dofs = []
        for c in range(2):
            d = basis.nodal_dofs[c, inner]
            u0[d] = UI * mesh.p[c, inner] / r_nodes[inner]
            dofs.append(d)
        if element == "P2":
            f = mesh.facets
            fin = np.nonzero((r_nodes[f[0]] < RI + 1e-9) & (r_nodes[f[1]] < RI + 1e-9))[0]
            mid = 0.5 * (mesh.p[:, f[0, fin]] + mesh.p[:, f[1, fin]])
            for c in range(2):
                d = basis.facet_dofs[c, fin]
                u0[d] = UI * mid[c] / np.hypot(*mid)  # boundary data g = u_i x/|x| at the dof
                dofs.append(d)
        D = np.concatenate(dofs)
        x = skfem.solve(*skfem.condense(K, x=u0, D=D))
        t_solve.append(time.perf_counter() - t)
        n_fixed = len(D)
    a, b = exact(nu)
    ux, uy = x[basis.nodal_dofs[0]], x[basis.nodal_dofs[1]]
    r = np.hypot(*mesh.p)
    ur = (ux * mesh.p[0] + uy * mesh.p[1]) / r
    err = float(np.max(np.abs(ur - (a * r + b / r))) / UI)
    ta, ts = statistics.median(t_asm[1:]), statistics.median(t_solve[1:])
    return dict(n_phi=n_phi, n_r=n_r, nu=nu, element=f"{element} (2D plane strain, displacement)",
                n_elements=int(mesh.t.shape[1]), n_dofs=int(basis.N), n_free_dofs=int(basis.N - n_fixed),
                nnz_k=int(K.nnz), assembly_s=ta, solve_s=ts, total_s=ta + ts, max_rel_error_ur=err)


def main():
    out_dir = sys.argv[1]
    os.makedirs(out_dir, exist_ok=True)
    result = dict(tool="scikit-fem", repeats=REPEATS, threads=1, rows=[])
    try:
        import scipy
        import skfem  # noqa: F401
        from importlib.metadata import version

        result["version"] = version("scikit-fem")
        result["scipy"] = scipy.__version__
        for n_phi, n_r in LEVELS:
            for nu in (0.3, 0.49):
                for element in ("Q1", "P2"):
                    row = solve_case(n_phi, n_r, nu, element)
                    print(json.dumps(row), file=sys.stderr)
                    result["rows"].append(row)
    except Exception as e:
        result["error"] = repr(e)
    text = json.dumps(result, indent=2)
    with open(os.path.join(out_dir, "fem_peers.json"), "w") as f:
        f.write(text)
    print(text)


if __name__ == "__main__":
    main()
