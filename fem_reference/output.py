"""VTU output (meshio): displacement, stresses, pore pressure and effective stresses.

Point data on the mesh vertices: ``displacement`` (3 components, z = 0, for ParaView),
``sxx, syy, sxy, szz`` (total), ``p`` and ``sxx_eff`` ... (effective). Stresses are the L2
projection of the (element-wise linear, P2) stress onto continuous P1; tension positive, p
compression positive. Cell data: ``region`` (index into the sorted subdomain names; the
names are in the file's field data).
"""
from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np
from skfem import ElementTriP1
from skfem.helpers import sym_grad

from .elasticity import stress_from_strain


def projected_stress(solution) -> dict[str, np.ndarray]:
    """Effective (skeleton) stresses projected on P1 vertex values (Pa, tension positive)."""
    sk = getattr(solution, "skeleton", solution)
    basis = sk.basis
    eps = sym_grad(basis.interpolate(sk.u))
    s = stress_from_strain(eps[0, 0], eps[1, 1], eps[0, 1], sk.E, sk.nu)
    pb = basis.with_element(ElementTriP1())
    return {k: pb.project(v)[: basis.mesh.nvertices] for k, v in s.items()}


def vertex_fields(solution) -> dict[str, np.ndarray]:
    sk = getattr(solution, "skeleton", solution)
    mesh = sk.basis.mesh
    (u1, b1), (u2, _) = sk.basis.split(sk.u)
    nv = mesh.nvertices
    disp = np.vstack([u1[b1.nodal_dofs[0]], u2[b1.nodal_dofs[0]], np.zeros(nv)]).T
    eff = projected_stress(solution)
    if hasattr(solution, "pore_pressure_at"):
        p = solution.pore_pressure_at(mesh.p)
    else:
        p = np.zeros(nv)
    out = {"displacement": disp, "p": p}
    for k, v in eff.items():
        out[k + "_eff"] = v
        out[k] = v - p if k != "sxy" else v
    return out


def write_vtu(path, solution) -> Path:
    """Write ``solution`` (elastic or groundwater) to a VTU file."""
    sk = getattr(solution, "skeleton", solution)
    mesh = sk.basis.mesh
    names = sorted(mesh.subdomains or {})
    region = np.full(mesh.nelements, -1, dtype=np.int32)
    for i, n in enumerate(names):
        region[mesh.subdomains[n]] = i
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    m = meshio.Mesh(np.vstack([mesh.p, np.zeros(mesh.nvertices)]).T, [("triangle", mesh.t.T)],
                    point_data=vertex_fields(solution), cell_data={"region": [region]},
                    field_data={n: np.array([i, 2]) for i, n in enumerate(names)})
    m.write(path)
    return path
