"""gmsh mesh from a plain outline, read back through meshio into a scikit-fem ``MeshTri``.

The outline is plain data (design.md, dependency rule): a dict with

- ``regions``: {name: polygon [[x, y], ...]}, e.g. "dike" and "foundation"; polygons may share
  edges;
- ``boundaries``: {name: [[[x0, y0], [x1, y1]], ...]}, straight segments on the outer boundary,
  e.g. "bottom", "left", "right", "ground_surface";
- ``interfaces`` (optional): {name: segments} inside the domain, e.g. "dike_base";
- ``lines`` (optional): {name: [polyline, ...]} curves embedded in the mesh so that element
  edges follow them, e.g. "water_table".

gmsh's OpenCASCADE kernel fragments the surfaces with the embedded curves; every resulting
curve and surface is matched back to its name by position and put in a named physical group.
The mesh is written as MSH 4.1, read with meshio (gmsh's own ``gmsh:`` sets dropped) and
converted with ``skfem.io.meshio.from_meshio``: ``mesh.boundaries[name]`` are facet indices
(embedded curves give interior facets), ``mesh.subdomains[name]`` element indices.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import meshio
import numpy as np
from skfem import MeshTri
from skfem.io.meshio import from_meshio

_GEOM_TOL = 1e-7


def rectangle_outline(width: float, depth: float, water_table: float | None = None) -> dict:
    """Outline of a plain layer ``[0, width] x [0, depth]`` (region "foundation").

    With ``water_table`` (an elevation strictly inside the layer) a horizontal line
    "water_table" is embedded, so element edges follow it.
    """
    if not (width > 0 and depth > 0):
        raise ValueError(f"width = {width}, depth = {depth}: both must be > 0")
    W, D = float(width), float(depth)
    lines = {}
    if water_table is not None:
        if not 0.0 < water_table < D:
            raise ValueError(f"water_table = {water_table} must satisfy 0 < water_table < {D}")
        lines["water_table"] = [[[0.0, water_table], [W, water_table]]]
    return {
        "regions": {"foundation": [[0.0, 0.0], [W, 0.0], [W, D], [0.0, D]]},
        "boundaries": {"bottom": [[[0.0, 0.0], [W, 0.0]]], "right": [[[W, 0.0], [W, D]]],
                       "ground_surface": [[[W, D], [0.0, D]]], "left": [[[0.0, D], [0.0, 0.0]]]},
        "lines": lines,
    }


def _point_in_polygon(pt, poly) -> bool:
    x, y = pt
    P = np.asarray(poly, float)
    inside = False
    for i in range(len(P)):
        (x1, y1), (x2, y2) = P[i], P[(i + 1) % len(P)]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def _dist_to_segment(pt, a, b) -> float:
    p, a, b = (np.asarray(v, float) for v in (pt, a, b))
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-300), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * ab)))


def _named_segments(outline) -> dict[str, list]:
    named = {}
    for group in ("boundaries", "interfaces"):
        for name, segs in outline.get(group, {}).items():
            named.setdefault(name, []).extend(segs)
    for name, polylines in outline.get("lines", {}).items():
        for pl in polylines:
            named.setdefault(name, []).extend([pl[i], pl[i + 1]] for i in range(len(pl) - 1))
    return named


def _check_outline(outline) -> None:
    if not isinstance(outline, dict) or not outline.get("regions"):
        raise ValueError("outline must be a dict with a non-empty 'regions' mapping")
    for name, poly in outline["regions"].items():
        if len(poly) < 3:
            raise ValueError(f"outline region {name!r} needs at least 3 vertices")
    if not outline.get("boundaries"):
        raise ValueError("outline must name its boundary segments under 'boundaries'")


def build_gmsh_model(outline: dict, element_size: float) -> None:
    """Build the fragmented, named geometry and a 2D mesh in the current gmsh model."""
    import gmsh

    occ = gmsh.model.occ
    surfaces = []
    for poly in outline["regions"].values():
        pts = [occ.addPoint(x, y, 0.0) for x, y in poly]
        lines = [occ.addLine(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
        surfaces.append((2, occ.addPlaneSurface([occ.addCurveLoop(lines)])))
    embedded = []
    for polylines in outline.get("lines", {}).values():
        for pl in polylines:
            pts = [occ.addPoint(x, y, 0.0) for x, y in pl]
            embedded += [(1, occ.addLine(pts[i], pts[i + 1])) for i in range(len(pts) - 1)]
    occ.fragment(surfaces, embedded)
    occ.synchronize()

    # surfaces -> region names (by centre of mass)
    by_region: dict[str, list[int]] = {}
    for dim, tag in gmsh.model.getEntities(2):
        com = occ.getCenterOfMass(dim, tag)[:2]
        name = next((n for n, poly in outline["regions"].items()
                     if _point_in_polygon(com, poly)), None)
        if name is None:
            raise RuntimeError(f"gmsh surface {tag} at {com} lies in no outline region")
        by_region.setdefault(name, []).append(tag)
    # curves -> boundary / interface / line names (centre and both end points on a segment)
    named = _named_segments(outline)
    by_curve: dict[str, list[int]] = {}
    for dim, tag in gmsh.model.getEntities(1):
        probe = [occ.getCenterOfMass(dim, tag)[:2]]
        for _, ptag in gmsh.model.getBoundary([(dim, tag)], oriented=False):
            probe.append(gmsh.model.getValue(0, ptag, [])[:2])
        for name, segs in named.items():
            if all(min(_dist_to_segment(q, a, b) for a, b in segs) < _GEOM_TOL for q in probe):
                by_curve.setdefault(name, []).append(tag)
                break
    for name, tags in by_region.items():
        gmsh.model.addPhysicalGroup(2, tags, name=name)
    for name, tags in by_curve.items():
        gmsh.model.addPhysicalGroup(1, tags, name=name)
    missing = [n for n in outline["boundaries"] if n not in by_curve]
    if missing:
        raise RuntimeError(f"no gmsh curve matched the boundary group(s) {missing}")

    gmsh.option.setNumber("Mesh.MeshSizeMax", element_size)
    gmsh.option.setNumber("Mesh.MeshSizeMin", 0.0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay
    gmsh.option.setNumber("Mesh.ElementOrder", 1)
    gmsh.model.mesh.generate(2)


def _clean(m: meshio.Mesh) -> meshio.Mesh:
    """Drop gmsh's own sets and data, vertex cells, unused nodes and the z coordinate."""
    keep = [i for i, c in enumerate(m.cells) if c.type in ("triangle", "line")]
    cells = [m.cells[i] for i in keep]
    used = np.unique(np.concatenate([c.data.ravel() for c in cells]))
    remap = -np.ones(len(m.points), dtype=np.int64)
    remap[used] = np.arange(len(used))
    cells = [meshio.CellBlock(c.type, remap[c.data]) for c in cells]
    cell_sets = {name: [np.asarray(v[i]) if v[i] is not None else np.array([], int)
                        for i in keep]
                 for name, v in m.cell_sets.items() if not name.startswith("gmsh:")}
    return meshio.Mesh(m.points[used, :2], cells, cell_sets=cell_sets)


def mesh_outline(outline: dict, element_size: float, msh_path: str | os.PathLike | None = None
                 ) -> MeshTri:
    """Mesh ``outline`` with gmsh at target size ``element_size`` (m); return a ``MeshTri``.

    P1 geometry (straight-sided triangles); quadratic fields come from ``ElementTriP2`` on
    it. gmsh is initialised, made quiet (``General.Terminal = 0``) and finalised here. With
    ``msh_path`` the MSH 4.1 file is kept there.
    """
    _check_outline(outline)
    if not (element_size > 0 and np.isfinite(element_size)):
        raise ValueError(f"element_size = {element_size} must be > 0")
    import gmsh

    own = not gmsh.isInitialized()
    if own:
        # interruptible=False: no SIGINT handler, so meshing also works off the main thread
        # (Dask workers run tasks in threads).
        gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("sphfem")
        build_gmsh_model(outline, element_size)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.option.setNumber("Mesh.Binary", 0)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(msh_path) if msh_path is not None else Path(tmp) / "mesh.msh"
            gmsh.write(str(path))
            m = meshio.read(path, file_format="gmsh")
        gmsh.model.remove()
    finally:
        if own:
            gmsh.finalize()
    return from_meshio(_clean(m))


def facet_dofs(basis, boundary: str, component: str | None = None):
    """All DOFs of a named boundary, optionally one component ("u^1", "u^2"): nodal and
    (for P2) facet DOFs alike."""
    return basis.get_dofs(basis.mesh.boundaries[boundary]).all(component)
