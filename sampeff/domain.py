"""Texture domains: what a face's texels are counted against (DESIGN §2).

A domain is a texture with its UVs wrapping (``unit``), one UDIM tile of a
texture (``udim``: tile ``1001 + u + 10 v``), or the UV bounding box of a
texture's faces (``bbox``); ``auto`` picks UDIM when a texture's name carries a
UDIM token and the charts fit the tiles, else the unit square.  Here: the mode
and each face's domain (:func:`_resolve_domain`, :func:`_face_domains`), the
texture sizes, the UDIM tiles, and each domain's coverage and extent (the
share of its texels that faces cover, and the part of the texture it spans).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._backend import use_compiled as _compiled
from .errors import InvalidMeshError

__all__ = [
    "DEFAULT_TEXTURE_SIZE",
    "DOMAINS",
    "MAX_COVERAGE_TESTS",
    "Coverage",
    "coarse_grid_reason",
    "domain_corners",
    "domain_coverage",
    "domain_extent",
    "udim_tiles",
    "uv_coverage",
    "uv_outside_unit_mask",
]

#: texture-domain modes: the stored texture with wrapping, UDIM tiles, or the UV bounding box
DOMAINS = ("auto", "unit", "udim", "bbox")

#: texture size assumed when neither the file nor the caller gives one
DEFAULT_TEXTURE_SIZE = (1024, 1024)

#: image-name tokens that mark a UDIM texture set
_UDIM_TOKENS = ("<udim>", "<uvtile>", "%(udim)", ".1001.", "_1001.", "1001.")


def _texture_sizes(mesh, texture_size):
    sizes, sources = [], []
    for tex in mesh.textures:
        if texture_size is not None:
            sizes.append(tuple(int(x) for x in texture_size))
            sources.append("option")
        elif tex.size is not None:
            sizes.append(tuple(int(x) for x in tex.size))
            sources.append("image")
        else:
            sizes.append(DEFAULT_TEXTURE_SIZE)
            sources.append("assumed")
    return sizes, sources


def _is_udim_name(tex):
    text = " ".join(x for x in (tex.name, tex.image or "") if x).lower()
    return any(tok in text for tok in _UDIM_TOKENS)


def _resolve_domain(mesh, domain, chart_labels):
    """Domain mode, a reason, and the UDIM tile per face (or None)."""
    if domain not in DOMAINS:
        raise InvalidMeshError(f"domain: expected one of {', '.join(DOMAINS)}, got {domain!r}")
    outside = uv_outside_unit_mask(mesh.uv, mesh.uv_faces)
    if domain in ("unit", "bbox"):
        return domain, "requested", None, outside
    if domain == "auto" and not outside.any():
        return "unit", "all UVs inside [0, 1]", None, outside
    tiles, valid, bad_chart = udim_tiles(mesh.uv, mesh.uv_faces, chart_labels)
    if domain == "udim":
        if not valid:
            raise InvalidMeshError(
                f"{mesh.source}: --domain udim: chart {bad_chart} straddles a UDIM tile border "
                "or lies outside u in [0, 10], v >= 0"
            )
        return "udim", "requested", tiles, outside
    # auto, with UVs outside the unit square
    if valid and any(_is_udim_name(t) for t in mesh.textures):
        return "udim", "texture name carries a UDIM token", tiles, outside
    reason = "stored texture, UVs wrap (repeat)"
    if valid and len(np.unique(tiles)) > 1:
        reason += f"; the layout fits {len(np.unique(tiles))} UDIM tiles (use --domain udim)"
    return "unit", reason, None, outside


def _face_domains(face_texture, n_textures, tiles):
    """``(keys, face_domain)``: the textures, or the (texture, tile) rows, that faces use, and
    each face's (None when there is one domain)."""
    if tiles is None and n_textures == 1:
        return np.zeros(1, dtype=np.int64), None  # every face on texture 0
    if tiles is None:
        used = np.flatnonzero(np.bincount(face_texture, minlength=n_textures))
        if len(used) == n_textures:
            return used.astype(np.int64), face_texture.astype(np.int64)
        remap = np.zeros(n_textures, dtype=np.int64)
        remap[used] = np.arange(len(used))
        return used.astype(np.int64), remap[face_texture]
    # (texture, tile) rows, numbered as np.unique(rows, axis=0) would (by texture, then tile);
    # UDIM tiles have no upper bound (v >= 0): one number per row where it fits
    texture = np.asarray(face_texture, dtype=np.int64)
    tiles = np.asarray(tiles, dtype=np.int64)
    if not len(tiles):
        return np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64)
    low = int(tiles.min())
    span = int(tiles.max()) - low + 1
    n_keys = n_textures * span
    if n_keys >= 2**62:  # (tiles far apart, past int64 products: the rows themselves)
        pairs = np.c_[texture, tiles]
        keys, face_domain = np.unique(pairs, axis=0, return_inverse=True)
        return keys, face_domain.ravel()
    code = texture * span + (tiles - low)
    if n_keys <= max(4 * len(code), 1 << 16):  # a count per possible row: linear
        used = np.flatnonzero(np.bincount(code, minlength=n_keys))
        remap = np.zeros(n_keys, dtype=np.int64)
        remap[used] = np.arange(len(used))
        face_domain = remap[code]
    else:  # few rows spread over a wide range of tiles: sort the numbers
        used, face_domain = np.unique(code, return_inverse=True)
    return np.c_[used // span, used % span + low], face_domain.ravel()


def uv_outside_unit_mask(uv, uv_faces, *, backend="auto"):
    """Faces with a UV corner outside the unit square ``[0, 1]²``.

    ``backend`` as in :func:`uv_charts` (same result).

    Examples
    --------
    >>> uv_outside_unit_mask([[0.0, 0], [1, 0], [0, 1.5]], [[0, 1, 2], [0, 1, 0]]).tolist()
    [True, False]
    """
    if _compiled(backend, len(uv_faces)):
        from ._chartsnb import outside_unit

        return outside_unit(uv, uv_faces)
    uv = np.asarray(uv, dtype=np.float64)
    out = ((uv < 0.0) | (uv > 1.0)).any(axis=1)
    return out[np.asarray(uv_faces)].any(axis=1)


def udim_tiles(uv, uv_faces, labels, *, tol=1e-6, backend="auto"):
    """UDIM tile of each face, and whether every chart sits inside one tile.

    Tiles follow the UDIM convention ``1001 + u_tile + 10 · v_tile`` with
    ``u_tile`` in 0..9 and ``v_tile >= 0``.

    Parameters
    ----------
    uv : (n_uv, 2) float array
    uv_faces : (n_faces, 3) int array
    labels : (n_faces,) int array
        Chart of each face.
    tol : float
        Corners within ``tol`` of a tile border count as inside the tile.
    backend : {"auto", "numpy", "compiled"}
        The tiles face by face in numpy or in one compiled pass (``auto``: from
        :data:`sampeff._backend.COMPILED_MIN_FACES` faces on); the same tiles.

    Returns
    -------
    tile : (n_faces,) int64 array
        UDIM number of each face (from its centroid).
    valid : bool
        True when every corner lies in ``u ∈ [0, 10]``, ``v ≥ 0`` and no chart
        or face straddles a tile border.
    straddling_chart : int or None
        First chart found that straddles a border (None when ``valid``).

    Examples
    --------
    >>> uv = [[0.1, 0.1], [0.9, 0.1], [0.1, 0.9], [1.1, 0.1], [1.9, 0.1], [1.1, 0.9]]
    >>> udim_tiles(uv, [[0, 1, 2], [3, 4, 5]], np.array([0, 1]))[:2]
    (array([1001, 1002]), True)
    """
    uv = np.asarray(uv, dtype=np.float64)
    uv_faces = np.asarray(uv_faces, dtype=np.int64)
    labels = np.asarray(labels, dtype=np.int64)
    if _compiled(backend, len(uv_faces)):
        from ._chartsnb import udim_face_tiles

        tile, ok_face = udim_face_tiles(uv, uv_faces, tol)
    else:
        corners = uv[uv_faces]  # (n, 3, 2)
        tile_uv = np.floor(corners.mean(axis=1)).astype(np.int64)
        tile = 1001 + tile_uv[:, 0] + 10 * tile_uv[:, 1]
        lo = tile_uv[:, None, :] - tol
        hi = tile_uv[:, None, :] + 1 + tol
        face_inside = ((corners >= lo) & (corners <= hi)).all(axis=(1, 2))
        in_range = (tile_uv[:, 0] >= 0) & (tile_uv[:, 0] <= 9) & (tile_uv[:, 1] >= 0)
        ok_face = face_inside & in_range
    n_charts = int(labels.max()) + 1 if len(labels) else 0
    # a chart straddles when a face's tile is not its first face's (the last write of a
    # fancy assignment wins: written in reverse, the first face's)
    first = np.zeros(n_charts, dtype=np.int64)
    first[labels[::-1]] = tile[::-1]
    bad_chart = np.zeros(n_charts, dtype=bool)
    bad_chart[labels[tile != first[labels]]] = True
    bad_chart[labels[~ok_face]] = True
    if bad_chart.any():
        return tile, False, int(np.flatnonzero(bad_chart)[0])
    return tile, True, None


class Coverage(NamedTuple):
    """How a set of UV triangles covers its texture domain, on a pixel grid."""

    #: share of pixel centres covered at least once
    covered: float
    #: share of the covered pixel centres covered twice or more
    overlap: float
    #: pixel centres counted with multiplicity / pixel centres covered once or more (>= 1)
    multiplicity: float
    #: grid resolution used (pixels per side)
    resolution: int


#: candidate pixel tests per chunk of the numpy rasterizer (memory bound)
_RASTER_CHUNK = 2_000_000


def _candidate_chunks(keep, count):
    """``(face, offset)`` of the candidate pixel tests of faces ``keep``, about
    ``_RASTER_CHUNK`` at a time; a face with more candidates is split, so memory
    stays bounded whatever the size of a triangle."""
    small = keep[count[keep] <= _RASTER_CHUNK]
    cum = np.cumsum(count[small])
    start = 0
    while start < len(small):
        stop = int(np.searchsorted(cum, (cum[start - 1] if start else 0) + _RASTER_CHUNK))
        stop = max(stop, start + 1)
        idx = small[start:stop]
        start = stop
        c = count[idx]
        yield np.repeat(idx, c), np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c)
    for f in keep[count[keep] > _RASTER_CHUNK].tolist():
        n = int(count[f])
        for first in range(0, n, _RASTER_CHUNK):
            offs = np.arange(first, min(first + _RASTER_CHUNK, n))
            yield np.full(offs.size, f), offs


#: pixel tests the coverage rasterizer may make before it coarsens its grid (compiled: ~1 s)
MAX_COVERAGE_TESTS = 200_000_000
#: and, in numpy, tests per grid pixel (layouts wrapping over ~30 tiles or more get a coarser
#: grid there; domain_coverage sends those to the compiled rasterizer)
_TESTS_PER_PIXEL = 64
#: pixel tests (bounding boxes) above which domain_coverage rasterizes compiled, whatever
#: the number of faces
_NUMPY_MAX_TESTS = 8_000_000


def uv_coverage(corners, resolution=512, *, max_candidates=MAX_COVERAGE_TESTS):
    """Rasterize UV triangles over the unit domain (wrapping) and measure overlap.

    Parameters
    ----------
    corners : (n_faces, 3, 2) float array
        Triangle corners in domain units: the domain is ``[0, 1)²`` and
        coordinates outside it wrap, as a repeating texture does.
    resolution : int
        Pixels per side of the test grid.  Pixel centres on a shared edge are
        counted once (top-left fill rule), so a watertight layout has no false
        overlap.
    max_candidates : int
        Upper bound on pixel tests; the grid is coarsened until it fits.

    Returns
    -------
    Coverage
        All NaN (and resolution 0) when even a 16×16 grid needs more than
        ``max_candidates`` tests (UVs wrapping over ~10^5 tiles or more): the
        overlap and the utilization are then unknown.  Layouts that wrap over
        many tiles get a coarser grid (at most about 64 tests per pixel), and
        tests run in chunks, so time and memory stay bounded whatever the
        size of the triangles.

    Examples
    --------
    Two triangles tiling the unit square, then the same square twice:

    >>> sq = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]], float)
    >>> uv_coverage(sq, 64)
    Coverage(covered=1.0, overlap=0.0, multiplicity=1.0, resolution=64)
    >>> uv_coverage(np.concatenate([sq, sq]), 64).overlap
    1.0
    """
    grid = _numpy_grid(corners, resolution, max_candidates)
    if grid is None:  # wrapping over ~10^5 tiles or more: overlaps not measured
        return Coverage(math.nan, math.nan, math.nan, resolution=0)
    res, p, lo, span, _ = grid
    count = span[:, 0] * span[:, 1]
    hits = np.zeros(res * res, dtype=np.int64)
    # CCW orientation for the edge functions
    area = (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (
        p[:, 1, 1] - p[:, 0, 1]
    ) * (p[:, 2, 0] - p[:, 0, 0])
    flip = area < 0
    p[flip] = p[flip][:, [0, 2, 1]]
    keep = np.flatnonzero((area != 0) & (count > 0))
    # large triangles one at a time on their own pixel block (no per-test gathers), the many
    # small ones in chunks of gathered tests; both with the same edge arithmetic
    big = count[keep] >= _BIG_FACE
    for f in keep[big].tolist():
        hits += _face_hits(p[f], lo[f], span[f], res)
    for face, offs in _candidate_chunks(keep[~big], count):
        w = span[face, 0]
        px = lo[face, 0] + offs % w
        py = lo[face, 1] + offs // w
        cx, cy = px + 0.5, py + 0.5
        inside = np.ones(len(face), dtype=bool)
        for k in range(3):
            a, b = p[face, k], p[face, (k + 1) % 3]
            dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
            e = dx * (cy - a[:, 1]) - dy * (cx - a[:, 0])
            top_left = (dy < 0) | ((dy == 0) & (dx < 0))
            inside &= (e > 0) | ((e == 0) & top_left)
        lin = (py[inside] % res) * res + (px[inside] % res)
        hits += np.bincount(lin, minlength=res * res)
    return _coverage(hits, res)


def _numpy_grid(corners, resolution, max_candidates):
    """The grid :func:`uv_coverage` rasterizes on: ``(res, corners in pixels, first pixel,
    pixel span, total tests)`` of each face, or None when even 16×16 needs more than
    ``max_candidates`` tests."""
    corners = np.asarray(corners, dtype=np.float64)
    res = int(resolution)
    while True:
        p = corners * res
        lo = np.floor(p.min(axis=1) - 0.5).astype(np.int64) + 1  # first centre >= min
        hi = np.floor(p.max(axis=1) - 0.5).astype(np.int64)  # last centre <= max
        span = np.maximum(hi - lo + 1, 0)
        # in float: a triangle over 10^9 tiles has more tests than int64 holds
        total = float((span[:, 0].astype(np.float64) * span[:, 1]).sum())
        # layouts wrapping over many tiles need no fine grid: keep the work near the grid size
        if total <= max_candidates and (
            total <= _TESTS_PER_PIXEL * res * res + 16 * len(p) or res <= 16
        ):
            return res, p, lo, span, total
        if res <= 16:
            return None
        res //= 2


#: triangles with at least this many candidate pixel tests are rasterized one by one
_BIG_FACE = 4096


def _face_hits(pt, lo, span, res):
    """Pixel-centre hits of one CCW triangle ``pt`` (pixel units) over its bounding block,
    in blocks of at most ``_RASTER_CHUNK`` pixels (a triangle over many tiles, alone, has up
    to ``MAX_COVERAGE_TESTS`` of them: gigabytes at once)."""
    hits = np.zeros(res * res, dtype=np.int64)
    width = min(int(span[0]), _RASTER_CHUNK)
    rows = max(1, _RASTER_CHUNK // width)
    for x0 in range(0, int(span[0]), width):
        xs = lo[0] + np.arange(x0, min(x0 + width, int(span[0])))
        for y0 in range(0, int(span[1]), rows):
            ys = lo[1] + np.arange(y0, min(y0 + rows, int(span[1])))
            cx, cy = (xs + 0.5)[None, :], (ys + 0.5)[:, None]
            inside = np.ones((len(ys), len(xs)), dtype=bool)
            for k in range(3):
                a, b = pt[k], pt[(k + 1) % 3]
                dx, dy = b[0] - a[0], b[1] - a[1]
                e = dx * (cy - a[1]) - dy * (cx - a[0])
                if (dy < 0) or (dy == 0 and dx < 0):  # top-left edge: centres on it are inside
                    inside &= e >= 0
                else:
                    inside &= e > 0
            lin = ((ys % res)[:, None] * res + (xs % res)[None, :])[inside]
            hits += np.bincount(lin, minlength=res * res)
    return hits


def _coverage(hits, res):
    covered = int((hits > 0).sum())
    total = int(hits.sum())
    n_pix = res * res
    return Coverage(
        covered=covered / n_pix,
        overlap=float((hits > 1).sum() / covered) if covered else 0.0,
        multiplicity=total / covered if covered else 1.0,
        resolution=res,
    )


def domain_corners(corners, mode, tile=None):
    """UV corners of a texture domain's faces, in that domain's unit square.

    Parameters
    ----------
    corners : (k, 3, 2) float array
        UV corners of the domain's faces.
    mode : {"unit", "udim", "bbox"}
        ``unit`` leaves them as they are (they wrap, as a repeating texture
        does); ``udim`` moves ``tile`` onto the first tile; ``bbox`` scales
        the corners' bounding box onto the unit square.
    tile : int, optional
        UDIM number (``udim`` only).

    Returns
    -------
    corners : (k, 3, 2) float64 array
    extent : (2,) float64 array
        Size of the domain in units of the texture: ``(1, 1)`` except for
        ``bbox``, where it is the box's size.

    Examples
    --------
    >>> c = np.array([[[2.5, 1.0], [3.0, 1.0], [2.5, 1.5]]])
    >>> domain_corners(c, "udim", 1013)[0][0].tolist()
    [[0.5, 0.0], [1.0, 0.0], [0.5, 0.5]]
    >>> [a.tolist() for a in domain_corners(c, "bbox")]
    [[[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]], [0.5, 0.5]]
    """
    corners = np.asarray(corners, dtype=np.float64)
    extent = np.ones(2)
    if mode == "udim":
        t = int(tile) - 1001
        corners = corners - np.array([t % 10, t // 10], dtype=np.float64)
    elif mode == "bbox" and len(corners):
        lo = corners.reshape(-1, 2).min(axis=0)
        ext = corners.reshape(-1, 2).max(axis=0) - lo
        extent = np.where(ext > 0, ext, 1.0)
        corners = (corners - lo) / extent
    return corners, extent


def domain_coverage(
    uv, uv_faces, face_ids, mode, tile=None, resolution=512, *, max_candidates=MAX_COVERAGE_TESTS,
    backend="auto",
):  # fmt: skip
    """:func:`uv_coverage` of some faces in their texture domain, and the domain's extent.

    The same as ``uv_coverage(domain_corners(uv[uv_faces[face_ids]], mode, tile)[0], ...)``
    without the ``(k, 3, 2)`` corner array: the compiled rasterizer reads the
    corners through the indices and applies the domain transform itself.

    Parameters
    ----------
    uv : (n_uv, 2) float array
    uv_faces : (n_faces, 3) int array
    face_ids : (k,) int array or None
        Faces of the domain (None: every face).
    mode, tile
        As in :func:`domain_corners`.
    resolution, max_candidates
        As in :func:`uv_coverage`.
    backend : {"auto", "numpy", "compiled"}
        ``auto`` compiles from :data:`sampeff._backend.COMPILED_MIN_FACES` faces on; both count the
        same pixels.

    Returns
    -------
    coverage : Coverage
    extent : (2,) float64 array

    Examples
    --------
    >>> uv = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    >>> domain_coverage(uv, np.array([[0, 1, 2], [0, 2, 3]]), np.array([0]), "unit", None, 64)[0]
    Coverage(covered=0.5078125, overlap=0.0, multiplicity=1.0, resolution=64)
    """
    n_ids = len(uv_faces) if face_ids is None else len(face_ids)
    if not _compiled(backend, n_ids):
        if face_ids is None:
            face_ids = np.arange(len(uv_faces))
        corners, extent = domain_corners(np.asarray(uv)[np.asarray(uv_faces)[face_ids]], mode, tile)
        box = (corners.max(axis=1) - corners.min(axis=1)) * resolution + 1.0
        tests = float((box[:, 0] * box[:, 1]).sum())
        # few faces but many pixel tests (UVs wrapping over many tiles, large overlapping
        # triangles): compiled, where the grid stays as asked, or is halved only as far as
        # the test budget needs, instead of coarsening to bound numpy's time
        fits = min(_NUMPY_MAX_TESTS, _TESTS_PER_PIXEL * resolution**2 + 16 * len(corners))
        if backend == "numpy" or tests <= fits:  # numpy keeps the asked grid then
            return uv_coverage(corners, resolution, max_candidates=max_candidates), extent
    from ._chartsnb import coverage_hits

    uv = np.asarray(uv, dtype=np.float64)
    extent = np.ones(2)
    shift = np.zeros(2)
    if mode == "udim":
        t = int(tile) - 1001
        shift = np.array([t % 10, t // 10], dtype=np.float64)
    elif mode == "bbox" and n_ids:
        from ._chartsnb import corner_bounds

        ids = np.arange(len(uv_faces)) if face_ids is None else face_ids
        lo, hi = corner_bounds(uv, uv_faces, ids)
        ext = hi - lo
        extent = np.where(ext > 0, ext, 1.0)
        shift = lo
    hits, res = coverage_hits(uv, uv_faces, face_ids, shift, extent, resolution, max_candidates)
    if hits is None:
        return Coverage(math.nan, math.nan, math.nan, resolution=0), extent
    return _coverage(hits, res), extent


def coarse_grid_reason(uv, uv_faces, face_ids, mode, tile=None, resolution=512, *,
                       max_candidates=MAX_COVERAGE_TESTS):  # fmt: skip
    """Why :func:`domain_coverage` measured on a coarser grid than ``resolution``, or not
    at all: the pixel tests that the bounding boxes of the faces' UV triangles need on the
    asked grid, and how many texture tiles the UVs span.

    Returns
    -------
    str
        A clause for the report's note, from the case that applies: UVs that wrap over
        several tiles, or (all in one tile) large, overlapping or long thin triangles.

    Examples
    --------
    A thousand triangles, each over the whole texture, all in [0, 1]:

    >>> uv = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> coarse_grid_reason(uv, np.zeros((1000, 3), int) + [0, 1, 2], None, "unit")
    'its UVs lie in one tile, but the bounding boxes of its UV triangles need 2.6e+08 pixel tests on the 512² grid (1e+03 per pixel; the budget is 2e+08): large, overlapping or long thin triangles'
    """
    uv = np.asarray(uv, dtype=np.float64)
    uv_faces = np.asarray(uv_faces)
    ids = np.arange(len(uv_faces)) if face_ids is None else np.asarray(face_ids)
    chunk = 1 << 20
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    for start in range(0, len(ids), chunk):
        c = uv[uv_faces[ids[start : start + chunk]]].reshape(-1, 2)
        lo, hi = np.minimum(lo, c.min(axis=0)), np.maximum(hi, c.max(axis=0))
    shift, scale = np.zeros(2), np.ones(2)
    if mode == "udim":
        t = int(tile) - 1001
        shift = np.array([t % 10, t // 10], dtype=np.float64)
    elif mode == "bbox" and len(ids):
        shift, scale = lo, np.where(hi > lo, hi - lo, 1.0)
    tests = 0.0
    for start in range(0, len(ids), chunk):
        p = (uv[uv_faces[ids[start : start + chunk]]] - shift) / scale * resolution
        first = np.floor(p.min(axis=1) - 0.5) + 1
        last = np.floor(p.max(axis=1) - 0.5)
        span = np.maximum(last - first + 1, 0.0)
        tests += float((span[:, 0] * span[:, 1]).sum())
    with np.errstate(invalid="ignore", over="ignore"):
        d_lo, d_hi = (lo - shift) / scale, (hi - shift) / scale
        tiles = np.maximum(np.ceil(d_hi) - np.floor(d_lo), 1.0) if len(ids) else np.ones(2)
    need = (f"the bounding boxes of its UV triangles need {tests:.2g} pixel tests on the "
            f"{resolution}² grid ({tests / resolution**2:.2g} per pixel; the budget is "
            f"{max_candidates:.0e})")  # fmt: skip
    if tiles[0] * tiles[1] > 1:
        return f"its UVs span {tiles[0]:.3g}x{tiles[1]:.3g} tiles, which wrap: {need}"
    return f"its UVs lie in one tile, but {need}: large, overlapping or long thin triangles"


def domain_extent(uv, uv_faces, face_ids, mode):
    """The ``extent`` of :func:`domain_corners` for the faces ``face_ids`` (no corner copy).

    Examples
    --------
    >>> uv = np.array([[0.0, 0], [0.5, 0], [0, 0.25]])
    >>> domain_extent(uv, np.array([[0, 1, 2]]), np.array([0]), "bbox").tolist()
    [0.5, 0.25]
    """
    if face_ids is None:
        face_ids = np.arange(len(uv_faces))
    if mode != "bbox" or len(face_ids) == 0:
        return np.ones(2)
    corners = np.asarray(uv, dtype=np.float64)[np.unique(np.asarray(uv_faces)[face_ids])]
    ext = corners.max(axis=0) - corners.min(axis=0)
    return np.where(ext > 0, ext, 1.0)
