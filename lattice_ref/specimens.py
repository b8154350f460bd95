"""Specimens: geometry parameters, the domain, and the boundary groups (clamped and driven
particles); ``build_mesh`` turns a specimen into a Mesh (damage-law.md section 4).

All lengths in m. Every specimen has a ``scale`` that multiplies all its lengths (small copies for
cross-checks). Groups:

- ``lspecimen`` (upside-down L): support = particles whose nucleus lies in the bottom
  ``support_depth`` of the leg (y < support_depth, the OAS rule of a box region containing the
  nuclei, damage-law.md 5); load = particles with a boundary face of positive area on the underside
  of the arm (y = depth - cutout_depth) inside the strip |x - (width - load_offset)| <= load_width/2
  (across the full thickness), driven along ``load_direction`` * y.
- ``lpanel`` (Winkler's L-shaped panel): the L of ``lspecimen`` (same parameters and load strip,
  thickness 0.1 m by default) with the bottom edge fixed instead of a clamped depth: support =
  particles with a boundary face of positive area on the bottom plane y = 0 (the prism's rule).
- ``prism`` (box): support = particles with a boundary face on y = 0, load = those with one on
  y = size_y, driven along ``direction`` * y (+1 tension, -1 compression).
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import time
from typing import ClassVar

import numpy as np

from .geometry import CLIP_TOL, DisconnectedCellError, Domain, Tessellation, rsa_nuclei, tessellate
from .mesh import BOUNDARY_FIELDS, GEOMETRY_FIELDS, Mesh
from .platen import LoadedFace, Platen, glue, platen_box

DEFAULT_RSA_TRIALS = 5000
DEFAULT_MIRROR_MARGIN = 2.0


def _param(default: float, doc: str, valid: str = "> 0"):
    return dataclasses.field(default=default, metadata={"doc": doc, "valid": valid})


class Specimen:
    """Base of the specimen dataclasses: parameters, validation, mesh groups."""
    name: ClassVar[str]

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ValueError(f"parameter {f.name!r} of {self.name} needs a number "
                                 f"({f.metadata['valid']}), got {value!r}")
            if f.metadata["valid"] == "> 0" and not value > 0:
                raise ValueError(f"parameter {f.name!r} of {self.name} must be > 0, got {value!r}")
            if f.metadata["valid"] == "+1 or -1" and value not in (1, -1):
                raise ValueError(f"parameter {f.name!r} of {self.name} must be +1 or -1, "
                                 f"got {value!r}")
            object.__setattr__(self, f.name, float(value))
        self._check()

    def _check(self) -> None:
        """Relations between parameters (ValueError naming the parameter and its range)."""

    @classmethod
    def describe(cls) -> list[str]:
        """One line per parameter: name, default, valid range, meaning."""
        return [f"{f.name}={f.default:g}  ({f.metadata['valid']})  {f.metadata['doc']}"
                for f in dataclasses.fields(cls)]

    def parameters(self) -> dict:
        return {"name": self.name, **dataclasses.asdict(self)}

    @property
    def volume(self) -> float:
        return self.domain.volume

    @property
    def domain(self) -> Domain:
        raise NotImplementedError

    @property
    def load_direction_vector(self) -> tuple[float, float, float]:
        """Unit vector along which the load particles are driven."""
        raise NotImplementedError

    def min_dimension(self) -> tuple[float, str]:
        """The smallest specimen dimension (m) and its name: the largest admissible l_min."""
        raise NotImplementedError

    def groups(self, tess: Tessellation, l_min: float) -> tuple[np.ndarray, np.ndarray]:
        """(support, load) particle indices of a tessellation of this specimen."""
        raise NotImplementedError

    def loaded_face(self) -> LoadedFace:
        """Where the load is applied (for a platen, lattice_ref.platen)."""
        raise NotImplementedError


def _in_range(name: str, value: float, lo: float, hi: float, specimen: str, closed=(False, True)):
    ok = (value >= lo if closed[0] else value > lo) and (value <= hi if closed[1] else value < hi)
    if not ok:
        brackets = ("[" if closed[0] else "(", "]" if closed[1] else ")")
        raise ValueError(f"parameter {name!r} of {specimen} must be in {brackets[0]}{lo:g}, "
                         f"{hi:g}{brackets[1]}, got {value:g}")


class _LShape:
    """Geometry shared by the L-shaped specimens (fields width, depth, cutout_width, cutout_depth,
    thickness, load_offset, load_width, load_direction, scale): the domain, the load strip on the
    underside of the arm and the checks of these parameters."""

    def _check_l(self) -> None:
        _in_range("cutout_width", self.cutout_width, 0, self.width, self.name, (False, False))
        _in_range("cutout_depth", self.cutout_depth, 0, self.depth, self.name, (False, False))

    def _check_load(self) -> None:
        _in_range("load_width", self.load_width, 0, self.cutout_width, self.name)
        _in_range("load_offset", self.load_offset, self.load_width / 2,
                  self.cutout_width - self.load_width / 2, self.name, (True, True))

    @property
    def domain(self) -> Domain:
        s = self.scale
        return Domain((s * self.width, s * self.depth, s * self.thickness),
                      (s * (self.width - self.cutout_width), s * (self.depth - self.cutout_depth)))

    @property
    def load_direction_vector(self) -> tuple[float, float, float]:
        return (0.0, float(self.load_direction), 0.0)

    def min_dimension(self) -> tuple[float, str]:
        dims = {"thickness": self.thickness, "cutout_width": self.cutout_width,
                "cutout_depth": self.cutout_depth, "width - cutout_width":
                self.width - self.cutout_width, "depth - cutout_depth":
                self.depth - self.cutout_depth}
        name = min(dims, key=dims.get)
        return self.scale * dims[name], name

    def load_group(self, tess: Tessellation, l_min: float) -> np.ndarray:
        """Particles with a boundary face of positive area on the underside of the arm inside
        the load strip (across the full thickness)."""
        face = self.loaded_face()
        half = face.width / 2
        return tess.touching(1, face.value, band=(0, face.centre_x - half, face.centre_x + half),
                             min_area=CLIP_TOL * l_min ** 2)

    def loaded_face(self) -> LoadedFace:
        """The underside of the arm, y = D - D1, at the load strip; a platen lies below it, in the
        cut-out, within x in [W - W1, W]."""
        s = self.scale
        return LoadedFace(value=s * (self.depth - self.cutout_depth), side=-1,
                          centre_x=s * (self.width - self.load_offset),
                          range_x=(s * (self.width - self.cutout_width), s * self.width),
                          z=(0.0, s * self.thickness), width=s * self.load_width,
                          depth_limit=s * self.cutout_depth, where="under the arm",
                          corner=(s * (self.width - self.cutout_width),
                                  s * (self.depth - self.cutout_depth)))


@dataclasses.dataclass(frozen=True)
class LSpecimen(_LShape, Specimen):
    """Upside-down L: arm [0, W] x [D - D1, D], leg [0, W - W1] x [0, D - D1], thickness t."""
    width: float = _param(0.5, "W, overall width (x)")
    depth: float = _param(0.5, "D, overall depth (y)")
    cutout_width: float = _param(0.25, "W1, width of the cut-out at the lower right")
    cutout_depth: float = _param(0.25, "D1, depth of the cut-out")
    thickness: float = _param(0.05, "t, thickness (z)")
    support_depth: float = _param(0.1, "particles with nucleus y < support_depth are clamped",
                                  "in (0, depth - cutout_depth]")
    load_offset: float = _param(0.03, "load strip centre, measured from the right edge",
                                "in [load_width/2, cutout_width - load_width/2]")
    load_width: float = _param(0.02, "width of the load strip on the underside of the arm",
                               "in (0, cutout_width]")
    load_direction: float = _param(1.0, "sign of the driven y displacement", "+1 or -1")
    scale: float = _param(1.0, "multiplies all lengths")
    name: ClassVar[str] = "lspecimen"

    def _check(self) -> None:
        self._check_l()
        _in_range("support_depth", self.support_depth, 0, self.depth - self.cutout_depth,
                  self.name)
        self._check_load()

    def groups(self, tess: Tessellation, l_min: float) -> tuple[np.ndarray, np.ndarray]:
        support = np.flatnonzero(tess.nucleus[:, 1] < self.scale * self.support_depth)
        return support, self.load_group(tess, l_min)


@dataclasses.dataclass(frozen=True)
class LPanel(_LShape, Specimen):
    """Winkler's L-shaped panel: the L of LSpecimen, 100 mm thick, the bottom edge y = 0 fixed."""
    width: float = _param(0.5, "W, overall width (x)")
    depth: float = _param(0.5, "D, overall depth (y)")
    cutout_width: float = _param(0.25, "W1, width of the cut-out at the lower right")
    cutout_depth: float = _param(0.25, "D1, depth of the cut-out")
    thickness: float = _param(0.1, "t, thickness (z)")
    load_offset: float = _param(0.03, "load strip centre, measured from the right edge",
                                "in [load_width/2, cutout_width - load_width/2]")
    load_width: float = _param(0.02, "width of the load strip on the underside of the arm",
                               "in (0, cutout_width]")
    load_direction: float = _param(1.0, "sign of the driven y displacement", "+1 or -1")
    scale: float = _param(1.0, "multiplies all lengths")
    name: ClassVar[str] = "lpanel"

    def _check(self) -> None:
        self._check_l()
        self._check_load()

    def groups(self, tess: Tessellation, l_min: float) -> tuple[np.ndarray, np.ndarray]:
        """support: particles with a boundary face of positive area on y = 0 (the whole bottom
        edge of the leg, fixed); load: as LSpecimen."""
        support = tess.touching(1, 0.0, min_area=CLIP_TOL * l_min ** 2)
        return support, self.load_group(tess, l_min)


@dataclasses.dataclass(frozen=True)
class Prism(Specimen):
    """Box [0, size_x] x [0, size_y] x [0, size_z], loaded along y."""
    size_x: float = _param(0.1, "size in x")
    size_y: float = _param(0.1, "size in y (loading direction)")
    size_z: float = _param(0.05, "size in z")
    direction: float = _param(1.0, "+1 tension, -1 compression (sign of the top displacement)",
                              "+1 or -1")
    scale: float = _param(1.0, "multiplies all lengths")
    name: ClassVar[str] = "prism"

    @property
    def domain(self) -> Domain:
        s = self.scale
        return Domain((s * self.size_x, s * self.size_y, s * self.size_z))

    @property
    def load_direction_vector(self) -> tuple[float, float, float]:
        return (0.0, float(self.direction), 0.0)

    def min_dimension(self) -> tuple[float, str]:
        dims = {"size_x": self.size_x, "size_y": self.size_y, "size_z": self.size_z}
        name = min(dims, key=dims.get)
        return self.scale * dims[name], name

    def groups(self, tess: Tessellation, l_min: float) -> tuple[np.ndarray, np.ndarray]:
        min_area = CLIP_TOL * l_min ** 2
        return (tess.touching(1, 0.0, min_area=min_area),
                tess.touching(1, self.scale * self.size_y, min_area=min_area))

    def loaded_face(self) -> LoadedFace:
        """The top face y = size_y; a platen lies on it, as wide as the prism by default."""
        s = self.scale
        return LoadedFace(value=s * self.size_y, side=1, centre_x=s * self.size_x / 2,
                          range_x=(0.0, s * self.size_x), z=(0.0, s * self.size_z),
                          width=s * self.size_x, depth_limit=np.inf, where="on the top face")


SPECIMENS: dict[str, type[Specimen]] = {cls.name: cls for cls in (LSpecimen, LPanel, Prism)}


def make_specimen(name: str, **params) -> Specimen:
    """The specimen ``name`` with ``params`` overriding its defaults (ValueError on bad input)."""
    if name not in SPECIMENS:
        raise ValueError(f"unknown specimen {name!r}; valid: {', '.join(SPECIMENS)}")
    cls = SPECIMENS[name]
    valid = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise ValueError(f"unknown parameter {unknown[0]!r} of {name}; valid: {', '.join(valid)}")
    return cls(**params)


def check_l_min(specimen: Specimen, l_min) -> float:
    """l_min must be a number in (0, smallest specimen dimension]."""
    largest, what = specimen.min_dimension()
    if isinstance(l_min, bool) or not isinstance(l_min, (int, float)) or not 0 < l_min <= largest:
        raise ValueError(f"l_min must be in (0, {largest:g}] m (the smallest dimension of "
                         f"{specimen.name}, {what}), got {l_min!r}")
    return float(l_min)


def build_mesh(specimen: Specimen, l_min: float, seed: int, rsa_trials: int = DEFAULT_RSA_TRIALS,
               mirror_margin: float = DEFAULT_MIRROR_MARGIN, timings: dict | None = None,
               log=None, platen: Platen | None = None) -> Mesh:
    """Nuclei (RSA, ``numpy.random.default_rng(seed)``), restricted Voronoi cells, groups -> Mesh;
    with ``platen``, a steel platen glued to the loaded face (lattice_ref.platen), which is then
    the driven group.

    ``info`` holds the specimen parameters, seed, l_min_m, load_direction, the RSA settings and
    statistics, the tessellation statistics and the platen: only what the mesh depends on, so that
    two builds of the same mesh write the same mesh.json. ``timings``, if given, receives the wall
    times of the phases [s]: ``rsa``, ``voronoi``, ``facets_mass`` (facets, cell mass and groups);
    ``log``, if given, is called with a line after each phase (progress of large meshes)."""
    l_min = check_l_min(specimen, l_min)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    if isinstance(rsa_trials, bool) or not isinstance(rsa_trials, int) or rsa_trials < 1:
        raise ValueError(f"rsa_trials must be an integer >= 1, got {rsa_trials!r}")
    if platen is not None:
        platen_box(specimen.loaded_face(), platen)          # fits, before any work
    t0 = time.perf_counter()
    nuclei, rsa = rsa_nuclei(specimen.domain, l_min, np.random.default_rng(seed), rsa_trials)
    t1 = time.perf_counter()
    if log is not None:
        log(f"mesh: {len(nuclei)} nuclei placed by RSA in {t1 - t0:.1f} s; tessellating ...")
    phases = {}
    try:
        tess = tessellate(nuclei, specimen.domain, l_min, mirror_margin, timings=phases)
    except DisconnectedCellError as err:
        raise DisconnectedCellError(err.particles, f"{specimen.name} seed {seed} "
                                    f"l_min {l_min:g} m") from None
    if log is not None:
        log(f"mesh: tessellated in {time.perf_counter() - t1:.1f} s")
    support, load = specimen.groups(tess, l_min)
    both = np.intersect1d(support, load)
    if len(both) or not len(support) or not len(load):
        raise ValueError(f"{specimen.name} is too small for l_min {l_min:g} m: {len(support)} "
                         f"support and {len(load)} load particles, {len(both)} in both groups")
    fields = {name: getattr(tess, name) for name in GEOMETRY_FIELDS + BOUNDARY_FIELDS}
    info = {"specimen": specimen.parameters(), "seed": int(seed), "l_min_m": l_min,
            "load_direction": list(specimen.load_direction_vector),
            "rsa": rsa, "mirror_margin_l_min": float(mirror_margin),
            "tessellation": dict(tess.stats)}
    if platen is not None:
        fields, support, load, info["platen"] = glue(tess, support, specimen.loaded_face(), platen,
                                                     l_min, seed, rsa_trials)
    if timings is not None:
        timings.update(rsa=t1 - t0, voronoi=phases["voronoi"],
                       facets_mass=time.perf_counter() - t1 - phases["voronoi"])
    return Mesh(**fields, support=support, load=load, info=info)
