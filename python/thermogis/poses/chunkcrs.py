"""The CRS of a georeferenced photogrammetry chunk, and its Earth-centred (geocentric) frame.

Metashape stores camera positions through a transform into the geocentric (ECEF) frame of the
chunk CRS's own datum — not necessarily WGS 84: a CH1903+/LV95 chunk is geocentric on Bessel 1841
(CH1903+), and reading it as WGS 84 ECEF is off by the datum shift (≈ 0.8 km there). So the
geocentric CRS is built from the datum of the chunk CRS's geodetic CRS (pyproj's
``GeocentricCRS(datum=…)``); going from it to the chunk CRS is then a pure conversion (same datum),
and to any other CRS PROJ applies the datum transformation the chunk CRS defines (its TOWGS84 or
the EPSG registry). Sources: Agisoft Metashape Python API reference (``Chunk.transform``, a
``ChunkTransform``: chunk ↔ world coordinates, the world being geocentric for a georeferenced
chunk); the datum: a real Metashape 1.7 project in CH1903+/LV95 (issue 12), whose cameras match
only in the Bessel geocentric frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pyproj import CRS, Transformer
from pyproj.crs import GeocentricCRS
from pyproj.exceptions import CRSError, ProjError

from ..errors import FormatError

# Camera centres within this distance of the ellipsoid count as "on the Earth's surface".
SURFACE_TOLERANCE_M = 100_000.0
# A translation this long moves internal coordinates to the Earth's surface: a geocentric frame.
GEOCENTRIC_TRANSLATION_M = 1_000_000.0


def parse_chunk_crs(text: str) -> CRS | None:
    """The CRS written in a chunk's ``<reference>`` (WKT, or an EPSG code); ``None`` if local.

    Raises a one-line :class:`FormatError` for a text PROJ cannot read.
    """
    t = text.strip()
    if not t or t.upper().startswith(("LOCAL_CS", "ENGCRS", "ENGINEERING")):
        return None
    try:
        crs = CRS.from_wkt(t) if "[" in t else CRS.from_user_input(t)
    except CRSError as e:
        raise FormatError(f"the chunk's coordinate system cannot be read ({_short(e)})",
                          fix="give --crs with the chunk's coordinate system (e.g. EPSG:2056)"
                          ) from None
    if crs.type_name.startswith("Engineering"):
        return None
    return crs


def _short(e: Exception) -> str:
    return str(e).splitlines()[0][:160]


def unbound(crs: CRS) -> CRS:
    """A BoundCRS's source CRS (the CRS itself, without its TOWGS84 hook)."""
    return crs.source_crs if crs.is_bound and crs.source_crs is not None else crs


def horizontal(crs: CRS) -> CRS:
    """The horizontal part of a compound CRS (the CRS itself otherwise)."""
    if crs.is_compound and crs.sub_crs_list:
        return crs.sub_crs_list[0]
    return crs


def geocentric_of(crs: CRS) -> CRS:
    """The geocentric CRS of ``crs``'s own datum (EPSG:4978 for a WGS 84 CRS)."""
    geod = unbound(horizontal(crs)).geodetic_crs
    if geod is None:
        raise FormatError(f"the chunk's coordinate system {crs.name!r} has no geodetic datum",
                          fix="give --crs with the chunk's coordinate system")
    if geod.is_geocentric:
        return geod
    # GeocentricCRS(datum=…) takes a datum but not a datum ensemble (WGS 84, ETRS89): build the
    # PROJJSON of a geodetic CRS with Cartesian axes around whichever the CRS holds
    js = GeocentricCRS(name=f"{geod.name} (geocentric)").to_json_dict()
    js.pop("datum", None)
    js.pop("datum_ensemble", None)
    js.pop("id", None)
    src = geod.to_json_dict()
    js.update({k: src[k] for k in ("datum", "datum_ensemble") if k in src})
    return CRS.from_json_dict(js)


@dataclass
class ChunkFrame:
    """A chunk CRS with its geocentric frame; converts geocentric positions to a target CRS."""

    crs: CRS  # as the file (or --crs) gives it
    notes: list[str] = field(default_factory=list)  # what :meth:`to` had to approximate

    @property
    def geocentric(self) -> CRS:
        """The geocentric CRS on the chunk's datum."""
        return geocentric_of(self.crs)

    def heights(self, ecef: np.ndarray) -> np.ndarray:
        """Ellipsoidal heights (m, on the chunk's datum) of geocentric points (N, 3)."""
        geod = unbound(horizontal(self.crs)).geodetic_crs
        assert geod is not None  # geocentric_of checked it
        tr = Transformer.from_crs(self.geocentric, geod.to_3d(), always_xy=True)
        p = np.asarray(ecef, dtype=np.float64).reshape(-1, 3)
        return np.asarray(tr.transform(p[:, 0], p[:, 1], p[:, 2])[2])

    def on_surface(self, ecef: np.ndarray) -> bool:
        """Whether every point lies within :data:`SURFACE_TOLERANCE_M` of the ellipsoid."""
        h = self.heights(ecef)
        return bool(np.all(np.isfinite(h)) and np.all(np.abs(h) < SURFACE_TOLERANCE_M))

    def lonlat(self, ecef: np.ndarray) -> tuple[float, float]:
        """Mean longitude, latitude (degrees, on the chunk's datum) of geocentric points."""
        geod = unbound(horizontal(self.crs)).geodetic_crs
        assert geod is not None
        tr = Transformer.from_crs(self.geocentric, geod.to_3d(), always_xy=True)
        c = np.asarray(ecef, dtype=np.float64).reshape(-1, 3).mean(0)
        lon, lat, _ = tr.transform(*c)
        return float(lon), float(lat)

    def to(self, target: CRS, ecef: np.ndarray) -> np.ndarray:
        """Geocentric points (N, 3) of the chunk's datum in ``target`` (3D) coordinates.

        Geocentric → the chunk's geographic 3D CRS (a conversion on the same ellipsoid), then to
        ``target`` with the chunk CRS's own definition, so PROJ finds its datum shift. A vertical
        CRS whose geoid grid PROJ lacks is refused in one line.
        """
        geod = unbound(horizontal(self.crs)).geodetic_crs
        assert geod is not None
        p = np.asarray(ecef, dtype=np.float64).reshape(-1, 3)
        tgt = target
        same = unbound(horizontal(target)).geodetic_crs
        if same is not None and same.datum == geod.datum:  # same datum: conversions only
            tgt = target if target.is_compound else unbound(target)
        try:
            step1 = Transformer.from_crs(self.geocentric, geod.to_3d(), always_xy=True)
            lon, lat, h = step1.transform(p[:, 0], p[:, 1], p[:, 2], errcheck=True)
            step2 = Transformer.from_crs(geod.to_3d(), tgt if tgt.is_compound else tgt.to_3d(),
                                         always_xy=True)
            x, y, z = step2.transform(lon, lat, h, errcheck=True)
            if "ballpark vertical" in step2.description:
                note = (f"PROJ knows no geoid model for the heights of {target.name!r}: "
                        f"heights written are ellipsoidal, in {horizontal(target).name!r}")
                if note not in self.notes:
                    self.notes.append(note)
        except ProjError as e:
            raise FormatError(
                f"PROJ cannot transform to {target.name!r} ({_short(e)})",
                fix="install the grid it names (projsync --file NAME) or give --crs with a "
                    "horizontal CRS such as EPSG:2056 (heights then stay ellipsoidal)") from None
        out = np.column_stack([x, y, z])
        if not np.all(np.isfinite(out)):
            raise FormatError(f"camera positions fall outside {target.name!r}",
                              fix="give --crs with a CRS that covers the survey")
        return out


def translation_is_geocentric(t: np.ndarray) -> bool:
    """Whether a transform's translation is Earth-radius sized (a geocentric frame)."""
    return float(np.linalg.norm(np.asarray(t, dtype=np.float64))) > GEOCENTRIC_TRANSLATION_M
