"""Particle geometry (damage-law.md section 4): nuclei by random sequential addition, a Voronoi
tessellation of the nuclei and of their mirror images restricted exactly to the specimen domain,
and the facet and cell quantities of the Mesh (sections 1.2 and 4.3-4.4).

Domain: the box [0, size] minus an optional cut-out C = [x0, size_x] x [0, y0] x [0, size_z]
(the L-specimen; x = x0, y = y0 is its re-entrant edge).

Boundary treatment (4.2). Nuclei are mirrored only across the six planes of the bounding box. The
whole domain lies on one side of each of them, so a mirror is never nearer to a domain point than
its original: the cell of a real nucleus in the Voronoi diagram of the real and mirrored points,
once it lies inside the box, is exactly its Voronoi cell restricted to the box, whichever mirrors
were used. Only the nuclei whose cells can reach a plane are mirrored (those within ``margin`` of
it, and those within ``margin`` of C across the four planes that bound C); a cell that still leaves
the box gets all its mirrors and the diagram is recomputed. The planes of the re-entrant corner are
never mirror planes: the mirror of a leg nucleus across x = x0 can be nearer to arm points above
the corner than any real nucleus and would steal their volume. Cells reaching into C are clipped
instead: P n L = (P n A) u (P n B) with the convex pieces A = {y >= y0} and B = {y <= y0, x <= x0}.
"""
from __future__ import annotations

import dataclasses
import itertools
import time

import numpy as np
from scipy.spatial import Voronoi, cKDTree

from .mesh import facet_frame

# Bounding-box planes in mirror order: (axis, side) with side 0 at coordinate 0, side 1 at size.
PLANES = tuple((axis, side) for axis in range(3) for side in (0, 1))
# Relative tolerances: on-plane test of vertices (times the domain size), and the volume/area
# fraction of a cell/polygon below which its part in the cut-out is treated as empty.
PLANE_TOL = 1e-12
CLIP_TOL = 1e-12
# Vertices of a real cell may lie outside the box (or off a boundary plane) by BOX_TOL * size.
BOX_TOL = 1e-9
OUTWARD = np.array([[-1.0, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 0, 1]])


@dataclasses.dataclass(frozen=True)
class Domain:
    """The box [0, size] minus the cut-out [x0, size_x] x [0, y0] x [0, size_z] if ``cutout``."""
    size: tuple[float, float, float]
    cutout: tuple[float, float] | None = None

    @property
    def volume(self) -> float:
        sx, sy, sz = self.size
        if self.cutout is None:
            return sx * sy * sz
        x0, y0 = self.cutout
        return (sx * sy - (sx - x0) * y0) * sz

    @property
    def tol(self) -> float:
        return PLANE_TOL * max(self.size)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Points of the box that are not strictly inside the cut-out."""
        p = np.asarray(points)
        inside = np.all((p >= 0) & (p <= np.asarray(self.size)), axis=1)
        if self.cutout is not None:
            x0, y0 = self.cutout
            inside &= ~((p[:, 0] > x0) & (p[:, 1] < y0))
        return inside


# ----------------------------------------------------------------------------------------------
# Nuclei


def rsa_nuclei(domain: Domain, l_min: float, rng: np.random.Generator, trials: int = 5000,
               batch: int = 4096) -> tuple[np.ndarray, dict]:
    """Random sequential addition (4.1): draw points uniformly in the domain, accept a point whose
    distance to every accepted one is >= l_min, stop after ``trials`` consecutive rejections.

    Candidates are drawn in the box (``batch`` triples of ``rng.random`` at a time); those outside
    the domain are discarded without counting as trials. Each batch is decided in drawing order
    (against the earlier batches by a k-d tree, within the batch greedily), so the result is the
    sequential one and does not depend on ``batch``. Returns (nuclei (n, 3), statistics)."""
    size = np.asarray(domain.size, dtype=float)
    accepted = np.zeros((0, 3))
    tree = None
    run = 0                       # consecutive rejections so far
    n_candidates = 0
    while True:
        cand = rng.random((batch, 3)) * size
        cand = cand[domain.contains(cand)]
        free = np.ones(len(cand), dtype=bool)
        if tree is not None:
            dist, _ = tree.query(cand, k=1, distance_upper_bound=l_min)
            free = dist >= l_min
        ok = _greedy_within(cand, free, l_min)
        # consecutive-rejection count after each candidate; stop where it reaches ``trials``
        idx = np.arange(len(cand))
        last_accept = np.maximum.accumulate(np.where(ok, idx, -1 - run))
        streak = idx - last_accept
        stop = np.flatnonzero(streak >= trials)
        end = stop[0] + 1 if len(stop) else len(cand)
        n_candidates += end
        new = cand[:end][ok[:end]]
        if len(new):
            accepted = np.concatenate([accepted, new])
            tree = cKDTree(accepted)
        if len(stop):
            break
        run = int(streak[-1]) if len(cand) else run
    fraction = len(accepted) * np.pi / 6 * l_min ** 3 / domain.volume
    return accepted, {"rsa_trials": int(trials), "rsa_candidates": int(n_candidates),
                      "rsa_packing_fraction": float(fraction)}


def _greedy_within(cand: np.ndarray, free: np.ndarray, l_min: float) -> np.ndarray:
    """Accept, in order, the free candidates that are >= l_min from every earlier accepted one."""
    ok = free.copy()
    idx = np.flatnonzero(free)
    if len(idx) < 2:
        return ok
    pairs = cKDTree(cand[idx]).query_pairs(l_min, output_type="ndarray")
    if len(pairs) == 0:
        return ok
    pairs = np.sort(pairs, axis=1)
    d = np.linalg.norm(cand[idx[pairs[:, 0]]] - cand[idx[pairs[:, 1]]], axis=1)
    pairs = pairs[d < l_min]
    pairs = pairs[np.lexsort((pairs[:, 0], pairs[:, 1]))]   # grouped by the later point
    later, starts = np.unique(pairs[:, 1], return_index=True)
    ends = np.append(starts[1:], len(pairs))
    acc = np.ones(len(idx), dtype=bool)
    for j, s, e in zip(later, starts, ends):
        acc[j] = not acc[pairs[s:e, 0]].any()
    ok[idx] = acc
    return ok


# ----------------------------------------------------------------------------------------------
# Tetrahedra and polygons


def tonon_inertia(vertices: np.ndarray, rho: float = 1.0):
    """Volume, centroid and inertia tensor about the centroid of tetrahedra (..., 4, 3).

    Tonon (2005), damage-law.md 4.4: with vertex coordinates r_j relative to the centroid and
    |det J| = 6 V, the second moments are int u w dV = rho |det J| P(u, w) / 120 with
    P(u, w) = sum_j sum_k u_j w_k + sum_j u_j w_j (so a = rho |det J| (S(y) + S(z)) / 60, ...,
    a' = rho |det J| P(y, z) / 120), and I = [[a, -b', -c'], [-b', b, -a'], [-c', -a', c]]."""
    v = np.asarray(vertices, dtype=float)
    centroid = v.mean(axis=-2)
    r = v - centroid[..., None, :]
    e1, e2, e3 = (r[..., k, :] - r[..., 0, :] for k in (1, 2, 3))
    det = np.abs(np.einsum("...i,...i->...", np.cross(e1, e2), e3))
    s = r.sum(axis=-2)
    p = np.einsum("...i,...j->...ij", s, s) + np.einsum("...ki,...kj->...ij", r, r)
    second = (rho * det / 120.0)[..., None, None] * p          # int r r^T dV
    tensor = np.trace(second, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) - second
    return rho * det / 6.0, centroid, tensor


def polygon_area_centroid(vertices: np.ndarray, offsets: np.ndarray, normal: np.ndarray):
    """Area and centroid of planar polygons stored as ``vertices[offsets[p]:offsets[p+1]]``.

    damage-law.md 1.2: fan triangles (c0, v_k, v_k+1) about the vertex mean c0, areas projected on
    the polygon's normal and taken positive, c = sum a_k (c0 + v_k + v_k+1) / 3 / sum a_k (one pass
    is exact for a planar polygon; for a convex one the area equals the fan about c)."""
    counts = np.diff(offsets)
    poly = np.repeat(np.arange(len(counts)), counts)
    c0 = _group_mean(vertices, poly, len(counts))
    nxt = _next_in_polygon(offsets)
    d1, d2 = vertices - c0[poly], vertices[nxt] - c0[poly]
    a = 0.5 * np.abs(np.einsum("ij,ij->i", np.cross(d1, d2), normal[poly]))
    area = np.bincount(poly, a, len(counts))
    tri = (c0[poly] + vertices + vertices[nxt]) / 3.0
    moment = np.stack([np.bincount(poly, a * tri[:, k], len(counts)) for k in range(3)], 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        centroid = np.where(area[:, None] > 0, moment / area[:, None], c0)
    return area, centroid


def _group_mean(values: np.ndarray, group: np.ndarray, n: int) -> np.ndarray:
    count = np.bincount(group, minlength=n)
    return np.stack([np.bincount(group, values[:, k], n) for k in range(3)], 1) / count[:, None]


def _next_in_polygon(offsets: np.ndarray) -> np.ndarray:
    """Index of the next vertex of the same polygon (cyclically) for every stored vertex."""
    nxt = np.arange(1, offsets[-1] + 1)
    nxt[offsets[1:] - 1] = offsets[:-1]
    return nxt


def _as_polygons(polygons: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    offsets = np.zeros(len(polygons) + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([len(p) for p in polygons])
    vertices = np.concatenate(polygons) if polygons else np.zeros((0, 3))
    return vertices, offsets


def clip_polygon(poly: np.ndarray, axis: int, value: float, sign: int, tol: float) -> np.ndarray:
    """The part of a convex polygon (m, 3) with sign * (x[axis] - value) <= 0 (Sutherland-Hodgman).

    Vertices within ``tol`` of the plane count as on it; new vertices are put exactly on it."""
    s = sign * (poly[:, axis] - value)
    if np.all(s <= tol):
        return poly
    if np.all(s >= -tol):
        return poly[:0]
    out = []
    m = len(poly)
    for k in range(m):
        q = (k + 1) % m
        if s[k] <= tol:
            out.append(poly[k])
        if (s[k] < -tol and s[q] > tol) or (s[k] > tol and s[q] < -tol):
            point = poly[k] + s[k] / (s[k] - s[q]) * (poly[q] - poly[k])
            point[axis] = value
            out.append(point)
    return np.array(out)


def clip_polyhedron(faces: list[np.ndarray], axis: int, value: float, sign: int, tol: float):
    """Clip a convex polyhedron (list of convex faces) to sign * (x[axis] - value) <= 0.

    Returns (faces, cap): every face clipped, plus the cap face on the plane (the intersection
    points ordered by angle), or (faces, None) when the plane does not cut the polyhedron."""
    if not faces:
        return [], None
    allv = np.concatenate(faces)
    s = sign * (allv[:, axis] - value)
    if np.all(s <= tol):
        return faces, None
    if np.all(s >= -tol):
        return [], None
    clipped, on_plane, cap = [], [], None
    for f in faces:
        g = clip_polygon(f, axis, value, sign, tol)
        if len(g) >= 3:
            clipped.append(g)
            on_plane.append(g[np.abs(g[:, axis] - value) <= tol])
            if len(on_plane[-1]) == len(g):      # a face on the plane is the cap itself
                cap = g
    if cap is None:
        cap = _convex_polygon(np.concatenate(on_plane), axis, tol)
        if cap is not None:
            clipped.append(cap)
    return clipped, cap


def _convex_polygon(points: np.ndarray, axis: int, tol: float):
    """The convex polygon on a plane x[axis] = const through ``points`` (its vertices, possibly
    repeated), ordered by angle about their mean; None if fewer than 3 distinct vertices."""
    u, v = (axis + 1) % 3, (axis + 2) % 3
    c = points.mean(axis=0)
    order = np.argsort(np.arctan2(points[:, v] - c[v], points[:, u] - c[u]), kind="stable")
    p = points[order]
    keep = np.linalg.norm(p - np.roll(p, 1, axis=0), axis=1) > tol
    if len(p) and not keep.any():
        return None
    p = p[keep]
    return p if len(p) >= 3 else None


def _polygon_area(poly: np.ndarray) -> float:
    """Area of one planar convex polygon (m, 3) by its fan about the vertex mean."""
    d = poly - poly.mean(axis=0)
    return 0.5 * float(np.linalg.norm(np.cross(d, np.roll(d, -1, axis=0)).sum(axis=0)))


# ----------------------------------------------------------------------------------------------
# Tessellation


@dataclasses.dataclass(frozen=True)
class Tessellation:
    """Cells and facets restricted to the domain (Mesh array fields, without the groups), plus the
    boundary faces: polygon ``boundary_vertices[boundary_offsets[p]:boundary_offsets[p+1]]`` of
    particle ``boundary_particle[p]`` with outward unit normal ``boundary_normal[p]``."""
    nucleus: np.ndarray
    cell_volume: np.ndarray
    cell_centroid: np.ndarray
    cell_inertia: np.ndarray
    facet_particles: np.ndarray
    facet_area: np.ndarray
    facet_centroid: np.ndarray
    facet_normal: np.ndarray
    facet_tangent1: np.ndarray
    facet_tangent2: np.ndarray
    facet_length: np.ndarray
    polygon_vertices: np.ndarray
    polygon_offsets: np.ndarray
    polygon_facet: np.ndarray
    boundary_vertices: np.ndarray
    boundary_offsets: np.ndarray
    boundary_particle: np.ndarray
    boundary_normal: np.ndarray
    domain: Domain
    stats: dict

    def boundary_area(self) -> np.ndarray:
        """Area of every boundary polygon."""
        area, _ = polygon_area_centroid(self.boundary_vertices, self.boundary_offsets,
                                        self.boundary_normal)
        return area

    def touching(self, axis: int, value: float, band: tuple[int, float, float] | None = None,
                 min_area: float = 0.0) -> np.ndarray:
        """Particles with a boundary face on the plane x[axis] = value whose area (within the band
        lo <= x[band_axis] <= hi when ``band = (band_axis, lo, hi)``) exceeds ``min_area``."""
        tol = BOX_TOL * max(self.domain.size)
        off = self.boundary_offsets
        counts = np.diff(off)
        poly = np.repeat(np.arange(len(counts)), counts)
        far = np.bincount(poly, np.abs(self.boundary_vertices[:, axis] - value) > tol, len(counts))
        area = np.zeros(len(counts))
        for p in np.flatnonzero(far == 0):
            g = self.boundary_vertices[off[p]:off[p + 1]]
            if band is not None:
                b_axis, lo, hi = band
                g = clip_polygon(clip_polygon(g, b_axis, hi, 1, 0.0), b_axis, lo, -1, 0.0)
            area[p] = _polygon_area(g) if len(g) >= 3 else 0.0
        hit = np.bincount(self.boundary_particle, area, len(self.nucleus))
        return np.flatnonzero(hit > min_area)


class DisconnectedCellError(RuntimeError):
    """A restricted cell whose arm and leg pieces meet only across the cut-out."""

    def __init__(self, particles, context: str = ""):
        self.particles = [int(p) for p in particles]
        where = f" ({context})" if context else ""
        super().__init__(f"particles {self.particles} would be disconnected{where}: their pieces "
                         "in the arm and in the leg touch only across the cut-out")


def tessellate(nuclei: np.ndarray, domain: Domain, l_min: float, margin: float = 2.0,
               chunk: int = 200_000) -> Tessellation:
    """The Voronoi tessellation of ``nuclei`` restricted to ``domain`` (module docstring).

    ``margin`` (in units of l_min) selects the nuclei that are mirrored; facets and cell mass
    properties follow damage-law.md 1.2 and 4.4 (``chunk`` tetrahedra at a time)."""
    nuclei = np.asarray(nuclei, dtype=float)
    n = len(nuclei)
    t0 = time.perf_counter()
    mirror = _initial_mirrors(nuclei, domain, margin * l_min)
    n_remirrored = 0
    for _ in range(3):
        points, plane = _mirrored_points(nuclei, domain, mirror)
        vor = Voronoi(points)
        rid = _Ridges(vor, n)
        bad = rid.cells_leaving_box(domain)
        if not len(bad):
            break
        n_remirrored += len(bad)
        mirror[:, bad] = True
    else:
        raise RuntimeError(f"{len(bad)} cells still leave the box after mirroring all their nuclei")
    t1 = time.perf_counter()
    tess = _assemble(nuclei, domain, rid, plane, chunk, l_min)
    t2 = time.perf_counter()
    tess.stats.update({"voronoi_points": int(len(points)), "mirrored_points": int(len(points) - n),
                       "remirrored_cells": int(n_remirrored), "voronoi_s": t1 - t0,
                       "facets_mass_s": t2 - t1})
    return tess


def _initial_mirrors(nuclei: np.ndarray, domain: Domain, margin: float) -> np.ndarray:
    """(6, n) flags: mirror nucleus i across plane k (PLANES order)."""
    size = np.asarray(domain.size)
    flags = np.zeros((len(PLANES), len(nuclei)), dtype=bool)
    for k, (axis, side) in enumerate(PLANES):
        dist = nuclei[:, axis] if side == 0 else size[axis] - nuclei[:, axis]
        flags[k] = dist < margin
    if domain.cutout is not None:
        x0, y0 = domain.cutout
        gap = np.hypot(np.maximum(x0 - nuclei[:, 0], 0.0), np.maximum(nuclei[:, 1] - y0, 0.0))
        near = gap < margin
        for k in (PLANES.index((0, 1)), PLANES.index((1, 0)), PLANES.index((2, 0)),
                  PLANES.index((2, 1))):
            flags[k] |= near
    return flags


def _mirrored_points(nuclei: np.ndarray, domain: Domain, mirror: np.ndarray):
    """Real nuclei followed by the flagged mirrors p' = 2 face - p (plane by plane, in nucleus
    order), and the plane index of every point (-1 for the real ones)."""
    pts, plane = [nuclei], [np.full(len(nuclei), -1)]
    for k, (axis, side) in enumerate(PLANES):
        p = nuclei[mirror[k]].copy()
        p[:, axis] = 2.0 * side * domain.size[axis] - p[:, axis]
        pts.append(p)
        plane.append(np.full(len(p), k))
    return np.concatenate(pts), np.concatenate(plane)


class _Ridges:
    """The Voronoi ridges with at least one real point, vertices ordered by angle about their mean
    in the ridge plane (qhull's order is not relied upon)."""

    def __init__(self, vor: Voronoi, n_real: int):
        rp = vor.ridge_points
        keep = np.flatnonzero(rp.min(axis=1) < n_real)
        lengths = np.fromiter(map(len, vor.ridge_vertices), dtype=np.int64, count=len(rp))
        flat = np.fromiter(itertools.chain.from_iterable(vor.ridge_vertices), dtype=np.int64,
                           count=int(lengths.sum()))
        start = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        counts = lengths[keep]
        ridge_of = np.repeat(np.arange(len(keep)), counts)
        pos = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        vid = flat[start[keep][ridge_of] + pos]
        self.points = vor.points
        self.n_real = n_real
        self.pair = np.sort(rp[keep], axis=1)                   # real index first
        self.offsets = np.concatenate([[0], np.cumsum(counts)])
        coords = vor.vertices[np.where(vid < 0, 0, vid)]
        d = self.points[self.pair[:, 1]] - self.points[self.pair[:, 0]]
        self.normal = d / np.linalg.norm(d, axis=1)[:, None]
        t1, t2 = facet_frame(self.normal)
        c = _group_mean(coords, ridge_of, len(keep))
        rel = coords - c[ridge_of]
        angle = np.arctan2(np.einsum("ij,ij->i", rel, t2[ridge_of]),
                           np.einsum("ij,ij->i", rel, t1[ridge_of]))
        order = np.lexsort((angle, ridge_of))
        self.vertices = coords[order]
        self.ridge_of = ridge_of
        self._unbounded_vertex = (vid < 0)[order]

    def cells_leaving_box(self, domain: Domain) -> np.ndarray:
        """Real cells that are unbounded or have a vertex outside the box by more than 1e-9 size."""
        tol = BOX_TOL * max(domain.size)
        outside = np.any((self.vertices < -tol) | (self.vertices > np.asarray(domain.size) + tol),
                         axis=1) | self._unbounded_vertex
        bad_ridge = np.bincount(self.ridge_of, outside, len(self.pair)) > 0
        cells = self.pair[bad_ridge].ravel()
        return np.unique(cells[cells < self.n_real])


def _assemble(nuclei, domain, rid: _Ridges, plane, chunk, l_min) -> Tessellation:
    n = len(nuclei)
    real_real = rid.pair[:, 1] < n
    # the plane of a boundary ridge is that of its mirror point (a ridge with the mirror of
    # another nucleus lies on the plane too, with zero area: see the module docstring)
    face_normal = rid.normal.copy()
    face_normal[~real_real] = OUTWARD[plane[rid.pair[~real_real, 1]]]
    # face-owner pairs for the cell tetrahedra: each ridge for each of its real points
    face = np.concatenate([np.arange(len(rid.pair)), np.flatnonzero(real_real)])
    owner = np.concatenate([rid.pair[:, 0], rid.pair[real_real, 1]])
    centre = _group_mean(rid.vertices, rid.ridge_of, len(rid.pair))
    volume, centroid, inertia = _cell_mass(rid.vertices, rid.offsets, centre, face, owner,
                                           nuclei, n, chunk)
    area, fcentroid = polygon_area_centroid(rid.vertices, rid.offsets, face_normal)

    # ridges and cells restricted to the domain at the cut-out: polys[r] replaces ridge r
    polys, clipped_cells, reentrant, corner = {}, [], [], 0
    if domain.cutout is not None:
        cand = _cutout_candidates(rid, domain, n)
        polys, clipped_cells, reentrant, piece_mass, corner = _clip_at_cutout(
            rid, domain, cand, face, owner, volume, area, nuclei)
        if clipped_cells:
            volume[clipped_cells], centroid[clipped_cells], inertia[clipped_cells] = piece_mass
        for r, pieces in polys.items():
            if pieces:
                pv, po = _as_polygons(pieces)
                a, c = polygon_area_centroid(pv, po, np.repeat(face_normal[r:r + 1], len(pieces),
                                                               axis=0))
                area[r], fcentroid[r] = a.sum(), (a[:, None] * c).sum(0) / a.sum()
            else:
                area[r] = 0.0

    # facets: real-real ridges of positive area, ordered by particle pair
    ff = np.flatnonzero(real_real & (area > CLIP_TOL * l_min ** 2))
    ff = ff[np.lexsort((rid.pair[ff, 1], rid.pair[ff, 0]))]
    vertices, offsets, poly_facet = _ridge_polygons(rid, ff, polys)
    pa, pb = rid.pair[ff, 0], rid.pair[ff, 1]
    d = nuclei[pb] - nuclei[pa]
    length = np.linalg.norm(d, axis=1)
    normal = d / length[:, None]
    t1, t2 = facet_frame(normal)

    # boundary faces: real-mirror ridges (clipped where needed) and the re-entrant faces
    bnd = np.flatnonzero(~real_real)
    bv, bo, b_ridge = _ridge_polygons(rid, bnd, polys)
    ev, eo = _as_polygons([g for _, g, _ in reentrant])
    return Tessellation(
        nucleus=nuclei, cell_volume=volume, cell_centroid=centroid, cell_inertia=inertia,
        facet_particles=np.stack([pa, pb], 1).astype(np.int64), facet_area=area[ff],
        facet_centroid=fcentroid[ff],
        facet_normal=normal, facet_tangent1=t1, facet_tangent2=t2, facet_length=length,
        polygon_vertices=vertices, polygon_offsets=offsets, polygon_facet=poly_facet,
        boundary_vertices=np.concatenate([bv, ev]),
        boundary_offsets=np.concatenate([bo, bo[-1] + eo[1:]]),
        boundary_particle=np.concatenate([rid.pair[bnd[b_ridge], 0],
                                          np.array([p for p, _, _ in reentrant], dtype=np.int64)]),
        boundary_normal=np.concatenate([face_normal[bnd[b_ridge]],
                                        np.array([m for _, _, m in reentrant]).reshape(-1, 3)]),
        domain=domain,
        stats={"clipped_cells": len(clipped_cells), "corner_cells": int(corner),
               "clipped_facets": int(sum(1 for r in polys if real_real[r]))})


def _select_polygons(vertices, offsets, which):
    counts = np.diff(offsets)[which]
    start = offsets[which]
    pos = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    idx = np.repeat(start, counts) + pos
    new_offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return vertices[idx], new_offsets


def _ridge_polygons(rid: _Ridges, which: np.ndarray, polys: dict):
    """Polygon arrays of the ridges ``which``: the unclipped ones first, then the pieces of the
    clipped ones (``polys``); and for every polygon its position in ``which``."""
    clipped = np.array([r in polys for r in which], dtype=bool)
    plain = np.flatnonzero(~clipped)
    v, o = _select_polygons(rid.vertices, rid.offsets, which[plain])
    pieces, owner = [], [plain]
    for k in np.flatnonzero(clipped):
        pieces.extend(polys[which[k]])
        owner.append(np.full(len(polys[which[k]]), k))
    pv, po = _as_polygons(pieces)
    return np.concatenate([v, pv]), np.concatenate([o, o[-1] + po[1:]]), np.concatenate(owner)


def _cell_mass(vertices, offsets, centre, face, owner, nuclei, n, chunk):
    """Volume, centroid and central inertia of cells from the tetrahedra (x_i, c_f, v_k, v_k+1)
    over the faces f of each cell (4.4); ``face``/``owner`` pair polygons with their cells."""
    counts = np.diff(offsets)[face]
    tri_face = np.repeat(np.arange(len(face)), counts)
    pos = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    i0 = offsets[face][tri_face] + pos
    nxt = _next_in_polygon(offsets)
    sums = [np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3, 3))]
    for s in range(0, len(i0), chunk):
        sl = slice(s, s + chunk)
        own = owner[tri_face[sl]]
        x = nuclei[own]
        tets = np.stack([x, centre[face[tri_face[sl]]], vertices[i0[sl]], vertices[nxt[i0[sl]]]],
                        axis=1)
        for total, part in zip(sums, _tet_moments(tets, x, own, n)):
            total += part
    return _central(*sums, nuclei)


def _tet_moments(tets, origin, cell, n):
    """Per-cell sums over tetrahedra: volume, first moment and inertia about the point ``origin``
    of each tetrahedron's cell (Tonon's central tensor plus V (|g|^2 I - g g^T), g relative)."""
    v, g, j = tonon_inertia(tets - origin[:, None, :])
    about = j + v[:, None, None] * _shift_tensor(g)
    return (np.bincount(cell, v, n),
            np.stack([np.bincount(cell, v * g[:, k], n) for k in range(3)], axis=1),
            np.stack([np.bincount(cell, about[:, a, b], n) for a in range(3) for b in range(3)],
                     axis=1).reshape(n, 3, 3))


def _shift_tensor(s: np.ndarray) -> np.ndarray:
    """|s|^2 I - s s^T for offsets s (k, 3) (parallel-axis term per unit mass)."""
    return np.einsum("k,ij->kij", np.einsum("ki,ki->k", s, s), np.eye(3)) - \
        np.einsum("ki,kj->kij", s, s)


def _central(vol, first, about, origin):
    """(V, centroid X, inertia about X) from the sums about ``origin``: J_G = J_o - V (|s|^2 I -
    s s^T), s = X - origin (parallel-axis rule)."""
    s = first / vol[:, None]
    return vol, origin + s, about - vol[:, None, None] * _shift_tensor(s)


def _piece_mass(pieces: list[list[np.ndarray]], owner: list[int], nuclei):
    """Mass properties of cells made of convex pieces, each decomposed into the tetrahedra
    (apex, c_f, v_k, v_k+1) from its vertex mean; returns (sorted cells, (V, X, J_G))."""
    tets, tet_owner = [], []
    for faces, cell in zip(pieces, owner):
        apex = np.concatenate(faces).mean(axis=0)
        for f in faces:
            tets.append(np.stack([np.broadcast_to(apex, f.shape),
                                  np.broadcast_to(f.mean(axis=0), f.shape),
                                  f, np.roll(f, -1, axis=0)], axis=1))
            tet_owner.append(np.full(len(f), cell))
    cells, local = np.unique(np.concatenate(tet_owner), return_inverse=True)
    sums = _tet_moments(np.concatenate(tets), nuclei[cells][local], local, len(cells))
    return cells, _central(*sums, nuclei[cells])


def _cutout_candidates(rid: _Ridges, domain: Domain, n: int) -> np.ndarray:
    """Real cells whose vertex bounding box reaches into the open cut-out."""
    x0, y0 = domain.cutout
    tol = domain.tol
    xmax = np.maximum.reduceat(rid.vertices[:, 0], rid.offsets[:-1])
    ymin = np.minimum.reduceat(rid.vertices[:, 1], rid.offsets[:-1])
    cell_xmax = np.full(n, -np.inf)
    cell_ymin = np.full(n, np.inf)
    for col in (0, 1):
        real = rid.pair[:, col] < n
        np.maximum.at(cell_xmax, rid.pair[real, col], xmax[real])
        np.minimum.at(cell_ymin, rid.pair[real, col], ymin[real])
    return np.flatnonzero((cell_xmax > x0 + tol) & (cell_ymin < y0 - tol))


def _split(faces, x0, y0, tol):
    """P n A, P n B and the caps of a convex polyhedron P: (arm faces, arm cap on y = y0,
    leg faces, leg cap on x = x0)."""
    arm, arm_cap = clip_polyhedron(faces, 1, y0, -1, tol)
    low, _ = clip_polyhedron(faces, 1, y0, 1, tol)
    leg, leg_cap = clip_polyhedron(low, 0, x0, 1, tol)
    return arm, arm_cap, leg, leg_cap


def _split_polygon(poly, x0, y0, tol):
    """R n A and R n B of a convex polygon (those with at least 3 vertices)."""
    arm = clip_polygon(poly, 1, y0, -1, tol)
    leg = clip_polygon(clip_polygon(poly, 1, y0, 1, tol), 0, x0, 1, tol)
    return [g for g in (arm, leg) if len(g) >= 3]


def _clip_at_cutout(rid, domain, cand, face, owner, volume, ridge_area, nuclei):
    """Restrict the candidate cells and their ridges to the domain (module docstring).

    A cell or ridge is clipped when its part in the cut-out exceeds CLIP_TOL of its volume/area.
    Returns ({ridge: its pieces in A and B}, clipped cells, re-entrant boundary faces
    [(particle, polygon, outward normal)], mass properties of the clipped cells, number of clipped
    cells with pieces in both A and B)."""
    x0, y0 = domain.cutout
    tol = domain.tol
    off = rid.offsets
    sel = np.flatnonzero(np.isin(owner, cand))
    by_cell = {int(c): [] for c in cand}
    for f, c in zip(face[sel], owner[sel]):
        by_cell[int(c)].append(int(f))
    polys, seen, clipped, reentrant, disconnected = {}, set(), [], [], []
    pieces, piece_owner, corner = [], [], 0
    for cell in map(int, cand):
        ridges = by_cell[cell]
        arm, arm_cap, leg, leg_cap = _split([rid.vertices[off[r]:off[r + 1]] for r in ridges],
                                            x0, y0, tol)
        parts = [p for p in (arm, leg) if p]
        if volume[cell] - sum(_polyhedron_volume(p) for p in parts) <= CLIP_TOL * volume[cell]:
            continue
        clipped.append(cell)
        corner += len(parts) == 2
        pieces.extend(parts)
        piece_owner.extend([cell] * len(parts))
        if arm_cap is not None:
            under = clip_polygon(arm_cap, 0, x0, -1, tol)
            if len(under) >= 3:
                reentrant.append((cell, under, np.array([0.0, -1.0, 0.0])))
            shared = clip_polygon(arm_cap, 0, x0, 1, tol)
            if leg and (len(shared) < 3 or
                        _polygon_area(shared) <= CLIP_TOL * _polygon_area(arm_cap)):
                disconnected.append(cell)
        if leg_cap is not None:
            reentrant.append((cell, leg_cap, np.array([1.0, 0.0, 0.0])))
        for r in ridges:
            if r in seen:
                continue
            seen.add(r)
            split = _split_polygon(rid.vertices[off[r]:off[r + 1]], x0, y0, tol)
            areas = [_polygon_area(p) for p in split]
            if ridge_area[r] - sum(areas) > CLIP_TOL * ridge_area[r]:
                polys[r] = [p for p, a in zip(split, areas) if a > CLIP_TOL * ridge_area[r]]
    if disconnected:
        raise DisconnectedCellError(disconnected)
    if not clipped:
        return polys, clipped, reentrant, None, corner
    cells, mass = _piece_mass(pieces, piece_owner, nuclei)
    order = np.searchsorted(cells, clipped)
    return polys, clipped, reentrant, tuple(m[order] for m in mass), corner


def _polyhedron_volume(faces: list[np.ndarray]) -> float:
    """Volume of a convex polyhedron: pyramids from its vertex mean over its faces."""
    apex = np.concatenate(faces).mean(axis=0)
    total = 0.0
    for f in faces:
        d = f - apex
        c = f.mean(axis=0) - apex
        total += abs(float(np.einsum("ij,j->", np.cross(d, np.roll(d, -1, axis=0)), c))) / 6.0
    return total
