"""Per-face stretch: Tissot axes, isotropy and the exact lattice spectral stretch Γ.

All functions are pure and vectorized over faces.  The definitions follow
Snyder & Mitchell, Sec. 2.2–2.3:

- metric tensor ``G = JᵀJ = [[a, b], [b, c]]``,
- singular values ``λ1 ≥ λ2``, area element ``τ = λ1 λ2``, isotropy ``α = λ2/λ1``,
- spectral stretch ``Γ = τ / min_{(n,m)≠0} ‖n S_s + m S_t‖``, with ``Γ ≤ λ1``.

With a sampling lattice ``L`` (see :mod:`sampeff.lattice`) Γ is taken on
``J L`` instead of ``J`` and is then in world units per *sample*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from ._backend import COMPILED_MIN_FACES
from ._backend import use_compiled as _use_compiled
from .errors import InvalidMeshError
from .jacobian import face_jacobians
from .lattice import lattice_bound_factor, reduce_basis, reduce_coefficients, sampling_lattice

__all__ = [
    "FaceMetrics",
    "metric_tensor",
    "singular_values",
    "spectral_stretch",
    "face_metrics",
    "face_metrics_by_texture",
    "max_gamma",
    "max_gamma_per_domain",
    "MaxGamma",
    "COMPILED_MIN_FACES",
]


def metric_tensor(jacobian):
    """Entries ``a = S_s·S_s``, ``b = S_s·S_t``, ``c = S_t·S_t`` of ``JᵀJ``.

    Parameters
    ----------
    jacobian : (n_faces, 3, 2) float array

    Returns
    -------
    a, b, c : (n_faces,) float64 arrays

    Examples
    --------
    >>> metric_tensor([[[2.0, 1.0], [0.0, 1.0], [0.0, 0.0]]])
    (array([4.]), array([2.]), array([2.]))
    """
    jac = np.asarray(jacobian, dtype=np.float64)
    ss, st = jac[:, :, 0], jac[:, :, 1]
    return (
        np.einsum("ij,ij->i", ss, ss),
        np.einsum("ij,ij->i", ss, st),
        np.einsum("ij,ij->i", st, st),
    )


def _cross_norm(u, v):
    cx = u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1]
    cy = u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2]
    cz = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    return np.sqrt(cx * cx + cy * cy + cz * cz)


def singular_values(jacobian, tau=None):
    """Singular values ``λ1 ≥ λ2`` of each 3×2 Jacobian (the Tissot axes).

    Parameters
    ----------
    jacobian : (n_faces, 3, 2) float array
    tau : (n_faces,) float array, optional
        Area element ``‖S_s × S_t‖`` when already known more accurately
        (from a reduced basis); computed from the columns otherwise.

    Returns
    -------
    sigma : (n_faces, 2) float64 array
        ``sigma[:, 0] >= sigma[:, 1]``.

    Notes
    -----
    ``λ1² = ((a+c) + √((a−c)² + 4b²)) / 2`` and ``λ2 = τ / λ1`` with
    ``τ = ‖S_s × S_t‖``, which avoids the cancellation of the closed form for
    ``λ2`` on anisotropic faces.

    Examples
    --------
    >>> singular_values([[[3.0, 0.0], [0.0, 1.0], [0.0, 0.0]]])
    array([[3., 1.]])
    """
    jac = np.asarray(jacobian, dtype=np.float64)
    a, b, c = metric_tensor(jac)
    lam1 = np.sqrt(0.5 * ((a + c) + np.hypot(a - c, 2.0 * b)))
    if tau is None:
        tau = _cross_norm(jac[:, :, 0], jac[:, :, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        # min(): rounding must not push λ2 above λ1 on conformal faces
        lam2 = np.where(lam1 > 0, np.minimum(tau / np.where(lam1 > 0, lam1, 1.0), lam1), 0.0)
    return np.stack([lam1, lam2], axis=1)


def spectral_stretch(jacobian, lattice=None):
    """Exact sampling spectral stretch Γ of each face on a sampling lattice.

    Parameters
    ----------
    jacobian : (n_faces, 3, 2) float array
        Texel space → surface.
    lattice : {"rect", "hex"}, (2, 2) array-like or None
        Sampling basis in texel units; ``None`` is the texel grid.

    Returns
    -------
    gamma : (n_faces,) float64 array
        World units per sample; ``Γ ≤ λ1 · |det L| / μ(L)`` (``= λ1`` on the
        texel grid).

    Notes
    -----
    ``Γ = τ_L / μ(J L)`` where ``τ_L = ‖(J L)_0 × (J L)_1‖`` and ``μ`` is the
    shortest nonzero lattice vector, found by Gauss reduction of the two 3D
    columns of ``J L`` (Snyder & Mitchell, Sec. 2.2 and Appendix).

    Examples
    --------
    A shear keeps λ1 large but the texel lattice it maps is still the unit
    square lattice, so Γ is 1:

    >>> J = [[[1.0, 1.0], [0.0, 1.0], [0.0, 0.0]]]
    >>> spectral_stretch(J), singular_values(J)[:, 0].round(6)
    (array([1.]), array([1.618034]))
    """
    jac = np.asarray(jacobian, dtype=np.float64)
    gamma, _ = _stretch_and_area(jac, sampling_lattice(lattice))
    return gamma


def _stretch_and_area(jac, basis):
    """Γ and the area element τ of J, both from the Gauss-reduced basis of J L.

    A unimodular change of basis keeps the lattice and its covolume, so the
    cross product of the reduced (short, nearly orthogonal) basis gives
    ``τ |det L|`` without the cancellation of ``‖S_s × S_t‖`` on sheared maps.
    """
    jl = jac if basis is None else jac @ basis
    ru, rv, _ = reduce_basis(jl[:, :, 0], jl[:, :, 1])
    tau_l = _cross_norm(ru, rv)
    with np.errstate(divide="ignore", invalid="ignore"):
        gamma = tau_l / np.sqrt(np.einsum("ij,ij->i", ru, ru))
    det = 1.0 if basis is None else abs(float(np.linalg.det(basis)))
    return gamma, tau_l / det


@dataclass(frozen=True, eq=False)
class FaceMetrics:
    """Per-face quantities of a UV map (axis 0 = faces).

    Degenerate faces follow DESIGN §3: a face with zero UV area and positive
    3D area has ``gamma = lambda1 = tau = inf`` (undersampled) and NaN
    ``a, b, c, lambda2, isotropy``; a face of zero 3D area has
    ``gamma = lambda1 = lambda2 = tau = 0`` and NaN isotropy.

    The metric tensor ``a, b, c`` and ``tau`` are None when the metrics were
    computed with ``full=False`` (scoring does not need them; per-face
    exports do).
    """

    a: np.ndarray | None
    b: np.ndarray | None
    c: np.ndarray | None
    #: area element λ1·λ2 = 3D area / texel area
    tau: np.ndarray | None
    lambda1: np.ndarray
    lambda2: np.ndarray
    #: λ2 / λ1 in [0, 1]
    isotropy: np.ndarray
    #: exact lattice spectral stretch, world units per sample
    gamma: np.ndarray
    area_3d: np.ndarray
    #: signed texel-space area, negative where mirrored
    uv_area: np.ndarray
    degenerate_uv_mask: np.ndarray
    degenerate_3d_mask: np.ndarray
    #: |det L|: texel area of one sample (1 on the texel grid)
    sample_area: float = 1.0
    #: λ1 · bound_factor bounds Γ (1 on the texel grid)
    bound_factor: float = 1.0

    @property
    def n_faces(self) -> int:
        return int(self.gamma.shape[0])

    @property
    def gamma_bound(self) -> np.ndarray:
        """Conservative bound on Γ: ``λ1 · |det L| / μ(L)`` (λ1 itself on texels)."""
        return self.lambda1 * self.bound_factor if self.bound_factor != 1.0 else self.lambda1

    @property
    def orientation(self) -> np.ndarray:
        """+1 / -1 / 0: sign of the UV area (mirrored faces are -1)."""
        return np.sign(self.uv_area).astype(np.int8)

    @property
    def density(self) -> np.ndarray:
        """Guaranteed texel density 1/Γ, samples per world unit."""
        with np.errstate(divide="ignore"):
            return 1.0 / self.gamma

    def as_dict(self) -> dict[str, np.ndarray]:
        """Every per-face array by name (for ``.npz`` / ``.csv`` export)."""
        out = {
            name: getattr(self, name)
            for name in (
                "a", "b", "c", "tau", "lambda1", "lambda2", "isotropy", "gamma",
                "area_3d", "uv_area", "degenerate_uv_mask", "degenerate_3d_mask",
            )
            if getattr(self, name) is not None
        }  # fmt: skip
        out["gamma_bound"] = self.gamma_bound
        out["density"] = self.density
        out["orientation"] = self.orientation
        return out




def _checked_arrays(vertices, faces, uv, uv_faces, texture_size, face_texture=None):
    """The arrays of the public per-face functions, validated as :func:`sampeff.make_uvmesh`
    does (shapes, finite values, indices in range, one UV triangle per face) and a texture
    size of positive finite values, ``(2,)`` or one row per texture (per face without
    ``face_texture``).  Raises :class:`InvalidMeshError` naming the array and row."""
    from .mesh import check_face_texture, check_index_array, check_points

    vertices = check_points("vertices", vertices, 3)
    uv = check_points("uv", uv, 2)
    faces = check_index_array("faces", faces, len(vertices), "vertices")
    uv_faces = check_index_array("uv_faces", uv_faces, len(uv), "uv")
    n = len(faces)
    if len(uv_faces) != n:
        raise InvalidMeshError(f"uv_faces: expected {n} rows (one per face), got {len(uv_faces)}")
    try:
        size = np.asarray(texture_size, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidMeshError(
            f"texture_size: expected (W, H) numbers, got {texture_size!r}"
        ) from None
    rows = "n_textures" if face_texture is not None else "n_faces"
    if not (size.shape == (2,) or (size.ndim == 2 and size.shape[1] == 2 and (
            face_texture is not None or len(size) == n))):  # fmt: skip
        raise InvalidMeshError(
            f"texture_size: expected (W, H) or one (W, H) row per {rows[2:-1]} "
            f"(({rows}, 2)), got shape {size.shape}"
        )
    if not (np.isfinite(size).all() and (size > 0).all()):
        raise InvalidMeshError(f"texture_size: expected positive finite sizes, got {size.tolist()}")
    if face_texture is not None:
        face_texture = check_face_texture(face_texture, n, len(size.reshape(-1, 2)),
                                          "texture_size")  # fmt: skip
        face_texture = np.ascontiguousarray(face_texture, dtype=np.int64)
    return vertices, faces, uv, uv_faces, size, face_texture


def face_metrics(
    vertices, faces, uv, uv_faces, texture_size=(1.0, 1.0), lattice=None, *, backend="auto"
):
    """Every per-face quantity of the paper for a UV-mapped triangle mesh.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (n_faces, 3) int array
    uv : (n_uv, 2) float array
    uv_faces : (n_faces, 3) int array
        UV corners of each face.
    texture_size : (2,) or (n_faces, 2) array-like
        ``(W, H)`` in texels (per face when textures differ).
    lattice : {"rect", "hex"}, (2, 2) array-like or None
        Sampling lattice in texel units.
    backend : {"auto", "numpy", "compiled"}
        ``compiled`` runs the fused numba kernel of :mod:`sampeff._stretchnb`;
        ``auto`` uses it from :data:`COMPILED_MIN_FACES` faces on.  Both give
        the same numbers to rounding.

    Returns
    -------
    FaceMetrics

    References
    ----------
    .. [1] J. Snyder and D. Mitchell, "Sampling-Efficient Mapping of Spherical
       Images", Microsoft Research technical report, 2001.

    Examples
    --------
    A right triangle stretched 3× along x with a 1×1 texture:

    >>> m = face_metrics([[0.0, 0, 0], [3, 0, 0], [0, 1, 0]], [[0, 1, 2]],
    ...                  [[0.0, 0], [1, 0], [0, 1]], [[0, 1, 2]])
    >>> m.lambda1, m.lambda2, m.gamma, m.isotropy.round(4)
    (array([3.]), array([1.]), array([3.]), array([0.3333]))
    """
    vertices, faces, uv, uv_faces, size, _ = _checked_arrays(
        vertices, faces, uv, uv_faces, texture_size
    )
    n = len(faces)
    if size.shape == (2,):
        return face_metrics_by_texture(
            vertices, faces, uv, uv_faces, size[None], np.zeros(n, dtype=np.int32),
            lattice, backend=backend,
        )  # fmt: skip
    if _use_compiled(backend, n):
        return face_metrics_by_texture(
            vertices, faces, uv, uv_faces, size, np.arange(n), lattice, backend="compiled"
        )
    fj = face_jacobians(vertices, faces, uv, uv_faces, size)
    return _metrics_from_jacobians(fj, sampling_lattice(lattice))




def face_metrics_by_texture(
    vertices, faces, uv, uv_faces, tex_size, face_texture, lattice=None, *, backend="auto",
    full=True,
):  # fmt: skip
    """:func:`face_metrics` with the texture size given per texture, not per face.

    Parameters
    ----------
    tex_size : (n_textures, 2) float array
        ``(W, H)`` of each texture.
    face_texture : (n_faces,) int array
        Texture of each face.
    full : bool
        Keep the metric tensor ``a, b, c`` and ``tau`` (None otherwise:
        scoring does not use them, and at 4M faces they take 128 MB).

    Other parameters are those of :func:`face_metrics`.

    Examples
    --------
    >>> m = face_metrics_by_texture([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]] * 2,
    ...                             [[0.0, 0], [1, 0], [0, 1]], [[0, 1, 2]] * 2,
    ...                             [[1, 1], [4, 4]], [0, 1])
    >>> m.gamma
    array([1.  , 0.25])
    """
    basis = sampling_lattice(lattice)
    tex_size = np.asarray(tex_size, dtype=np.float64).reshape(-1, 2)
    face_texture = np.asarray(face_texture)
    if _use_compiled(backend, len(face_texture)):
        from ._stretchnb import fused_face_metrics

        rows, deg_uv, deg_3d = fused_face_metrics(
            vertices, faces, uv, uv_faces, tex_size, face_texture, basis, full=full
        )
        if not full:
            rows.update(a=None, b=None, c=None, tau=None)
        return FaceMetrics(
            **rows,
            degenerate_uv_mask=deg_uv,
            degenerate_3d_mask=deg_3d,
            sample_area=float(abs(np.linalg.det(basis))),
            bound_factor=lattice_bound_factor(basis),
        )
    fj = face_jacobians(vertices, faces, uv, uv_faces, tex_size[face_texture])
    m = _metrics_from_jacobians(fj, basis)
    if not full:
        m = replace(m, a=None, b=None, c=None, tau=None)
    return m


class MaxGamma(NamedTuple):
    """The largest Γ of a mesh and how much work finding it took."""

    #: max Γ over the faces (∞ if a face has zero UV area and positive 3D area)
    gamma: float
    #: the face where it is reached (the lowest index of several), or -1
    face: int
    #: faces whose exact Γ was computed (the rest were ruled out by their λ1 bound)
    n_exact: int


#: faces evaluated exactly before the first bound test of :func:`max_gamma`
_MAX_GAMMA_FIRST = 256


def max_gamma(
    vertices, faces, uv, uv_faces, texture_size=(1.0, 1.0), lattice=None, *, face_mask=None,
    face_texture=None, backend="auto",
):  # fmt: skip
    """The exact ``max Γ`` (L∞ spectral stretch) without computing Γ on every face.

    Parameters
    ----------
    vertices, faces, uv, uv_faces
        As in :func:`face_metrics`.
    texture_size : (2,) or (n_textures, 2) array-like
        ``(W, H)``, one per texture when ``face_texture`` is given.
    lattice : {"rect", "hex"}, (2, 2) array-like or None
    face_mask : (n_faces,) bool array, optional
        Faces to take the maximum over (default: all).
    face_texture : (n_faces,) int array, optional
        Texture of each face, indexing ``texture_size``.
    backend : {"auto", "numpy", "compiled"}

    Returns
    -------
    MaxGamma
        ``gamma`` is bit for bit ``face_metrics(...).gamma[face_mask].max()``.

    Notes
    -----
    ``Γ ≤ λ1 · bound_factor`` (:func:`sampeff.lattice.lattice_bound_factor`),
    and λ1 needs no lattice reduction.  So: compute the bound of every face,
    take the exact Γ of the faces of largest bound, then of every face whose
    bound still exceeds the best Γ found — usually none.  The faces are
    chosen by partial selection (``argpartition``), not a full sort, and
    their Γ comes from the same code as :func:`face_metrics`, which is why
    the maximum is identical.

    References
    ----------
    .. [1] J. Snyder and D. Mitchell, "Sampling-Efficient Mapping of Spherical
       Images", Microsoft Research technical report, 2001.

    Examples
    --------
    >>> v = [[0.0, 0, 0], [3, 0, 0], [0, 1, 0], [0, 2, 0]]
    >>> max_gamma(v, [[0, 1, 2], [0, 1, 3]], [[0.0, 0], [1, 0], [0, 1]], [[0, 1, 2]] * 2)
    MaxGamma(gamma=3.0, face=0, n_exact=2)
    """
    basis = sampling_lattice(lattice)
    vertices, faces, uv, uv_faces, _, face_texture = _checked_arrays(
        vertices, faces, uv, uv_faces, texture_size, face_texture
    )
    n = len(faces)
    face_mask = _checked_mask(face_mask, n)
    tex_size, face_texture = _texture_sizes(texture_size, face_texture, n)
    bound, exact = _bounds_and_exact(vertices, faces, uv, uv_faces, tex_size, face_texture,
                                     basis, backend)  # fmt: skip
    return _max_over(np.arange(n) if face_mask is None else np.flatnonzero(face_mask), bound, exact)


def _checked_mask(face_mask, n):
    if face_mask is None:
        return None
    mask = np.asarray(face_mask)
    if mask.shape != (n,) or mask.dtype != np.bool_:
        raise InvalidMeshError(
            f"face_mask: expected a bool array of shape ({n},), got {mask.dtype} array of "
            f"shape {mask.shape}"
        )
    return mask


def _texture_sizes(texture_size, face_texture, n):
    """``(W, H)`` rows as a float array and the face → texture index (zeros for one texture)."""
    tex_size = np.asarray(texture_size, dtype=np.float64).reshape(-1, 2)
    if face_texture is None:
        if len(tex_size) != 1:
            raise InvalidMeshError("texture_size: one (W, H) per texture needs face_texture")
        return tex_size, np.zeros(n, dtype=np.int32)
    return tex_size, np.asarray(face_texture)


def max_gamma_per_domain(
    vertices, faces, uv, uv_faces, texture_size, lattice=None, *, face_domain, n_domains,
    face_mask=None, face_texture=None, backend="auto",
):  # fmt: skip
    """:func:`max_gamma` of each domain (texture, UDIM tile) from one pass of λ1 bounds.

    Parameters
    ----------
    face_domain : (n_faces,) int array
        Domain of each face, ``0 .. n_domains - 1``.
    n_domains : int

    Other parameters are those of :func:`max_gamma` (``face_mask`` restricts
    every domain).

    Returns
    -------
    list of MaxGamma
        One per domain.

    Examples
    --------
    >>> v = [[0.0, 0, 0], [3, 0, 0], [0, 1, 0], [0, 2, 0]]
    >>> r = max_gamma_per_domain(v, [[0, 1, 2], [0, 1, 3]], [[0.0, 0], [1, 0], [0, 1]],
    ...                          [[0, 1, 2]] * 2, (1, 1), face_domain=[1, 0], n_domains=2)
    >>> [(x.gamma, x.face) for x in r]
    [(3.0, 1), (3.0, 0)]
    """
    vertices, faces, uv, uv_faces, _, face_texture = _checked_arrays(
        vertices, faces, uv, uv_faces, texture_size, face_texture
    )
    n = len(faces)
    face_mask = _checked_mask(face_mask, n)
    tex_size, face_texture = _texture_sizes(texture_size, face_texture, n)
    face_domain = np.asarray(face_domain)
    if face_domain.shape != (n,):
        raise ValueError(f"face_domain: expected shape ({n},), got {face_domain.shape}")
    bound, exact = _bounds_and_exact(vertices, faces, uv, uv_faces, tex_size,
                                     np.asarray(face_texture), sampling_lattice(lattice), backend)
    order = np.argsort(face_domain, kind="stable")
    starts = np.searchsorted(face_domain[order], np.arange(n_domains + 1))
    out = []
    for d in range(n_domains):
        ids = order[starts[d] : starts[d + 1]]
        if face_mask is not None:
            ids = ids[np.asarray(face_mask)[ids]]
        out.append(_max_over(ids, bound, exact))
    return out


def _bounds_and_exact(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, backend):
    """The λ1 bound of every face (times the lattice factor), and a function giving exact Γ."""
    n = len(faces)
    factor = lattice_bound_factor(basis)
    if _use_compiled(backend, n):
        from ._stretchnb import face_bounds, face_gammas

        bound = face_bounds(vertices, faces, uv, uv_faces, tex_size, face_texture)

        def exact(ids):
            return face_gammas(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, ids)
    else:
        faces_arr, uv_faces_arr = np.asarray(faces), np.asarray(uv_faces)
        fj = face_jacobians(vertices, faces_arr, uv, uv_faces_arr, tex_size[face_texture])
        bound = np.where(fj.degenerate_uv_mask, np.inf, 0.0)
        ok = ~(fj.degenerate_uv_mask | fj.degenerate_3d_mask)
        bound[ok] = singular_values(fj.jacobian[ok])[:, 0]
        bound[fj.degenerate_3d_mask] = 0.0
        del fj

        def exact(ids):
            sub = face_jacobians(vertices, faces_arr[ids], uv, uv_faces_arr[ids],
                                 tex_size[face_texture[ids]])  # fmt: skip
            return _metrics_from_jacobians(sub, basis).gamma
    if factor != 1.0:
        bound = bound * factor
    return bound, exact


def _max_over(candidates, bound, exact):
    """max Γ over the faces ``candidates`` (ascending face ids): exact Γ of the largest
    bounds, then of every face whose bound still exceeds the best Γ found.  The face is
    the lowest index of Γ = max: faces whose bound only equals the maximum are checked,
    lowest index first, until one reaches it (one chunk on a uniform mesh)."""
    if candidates.size == 0:
        return MaxGamma(math.nan, -1, 0)
    cb = bound[candidates]
    first = min(_MAX_GAMMA_FIRST, candidates.size)
    top = np.argpartition(-cb, first - 1)[:first] if first < candidates.size else np.arange(first)
    g = exact(candidates[top])
    best = float(g.max())
    done = np.zeros(candidates.size, dtype=bool)
    done[top] = True
    rest = np.flatnonzero((cb > best) & ~done)
    n_exact = first
    face = int(candidates[top[g == best]].min())
    if rest.size:
        g = exact(candidates[rest])
        n_exact += rest.size
        done[rest] = True
        if g.max() > best:
            best = float(g.max())
            face = int(candidates[rest[g == best]].min())
        elif g.max() == best:
            face = min(face, int(candidates[rest[g == best]].min()))
    # ties: faces not yet computed whose bound equals the maximum could reach it too
    tied = np.flatnonzero((cb >= best) & ~done & (candidates < face))
    for start in range(0, tied.size, _MAX_GAMMA_FIRST):
        chunk = tied[start : start + _MAX_GAMMA_FIRST]
        g = exact(candidates[chunk])
        n_exact += chunk.size
        if (g == best).any():
            face = int(candidates[chunk[g == best]].min())
            break
    return MaxGamma(best, face, n_exact)


def _lattice_bases(fj, ok, basis):
    """Bases of the lattices ``J L Z²`` of faces ``ok``, reduced before they are formed.

    ``J = E3 E2⁻¹ = E3 adj(E2) / det``: the lattice is ``E3`` applied to the
    coefficient lattice ``adj(E2) L Z²``, which is Gauss-reduced first
    (:func:`sampeff.lattice.reduce_coefficients`), so a UV triangle sheared
    1e12 times in texel space loses no accuracy to cancellation.
    """
    e, d = fj.edges[ok], fj.uv_edges[ok]
    adj = np.empty_like(d)  # [[d2t, -d2s], [-d1t, d1s]]
    adj[:, 0, 0], adj[:, 0, 1] = d[:, 1, 1], -d[:, 0, 1]
    adj[:, 1, 0], adj[:, 1, 1] = -d[:, 1, 0], d[:, 0, 0]
    c = adj if basis is None else adj @ basis
    cu, cv = reduce_coefficients(c[:, :, 0], c[:, :, 1], e)
    det = 2.0 * fj.uv_area[ok]
    wu = (e[:, :, 0] * cu[:, :1] + e[:, :, 1] * cu[:, 1:]) / det[:, None]
    wv = (e[:, :, 0] * cv[:, :1] + e[:, :, 1] * cv[:, 1:]) / det[:, None]
    return np.stack([wu, wv], axis=2)


def _metrics_from_jacobians(fj, basis):
    jac = fj.jacobian
    deg_3d = fj.degenerate_3d_mask
    deg_uv = fj.degenerate_uv_mask & ~deg_3d
    ok = ~(deg_3d | fj.degenerate_uv_mask)

    n = len(jac)
    a = np.full(n, np.nan)
    b = np.full(n, np.nan)
    c = np.full(n, np.nan)
    tau = np.zeros(n)
    lam1 = np.zeros(n)
    lam2 = np.zeros(n)
    gamma = np.zeros(n)
    iso = np.full(n, np.nan)

    # zero-3D-area faces with a valid UV triangle have a (near) zero Jacobian
    uv_ok = ~fj.degenerate_uv_mask
    a[uv_ok], b[uv_ok], c[uv_ok] = metric_tensor(jac[uv_ok])

    jo = jac[ok]
    is_rect = np.array_equal(basis, np.eye(2))
    gamma[ok], tau[ok] = _stretch_and_area(_lattice_bases(fj, ok, None), None)
    if not is_rect:
        gamma[ok], _ = _stretch_and_area(_lattice_bases(fj, ok, basis), None)
    sig = singular_values(jo, tau[ok])
    lam1[ok], lam2[ok] = sig[:, 0], sig[:, 1]
    iso[ok] = sig[:, 1] / sig[:, 0]

    for arr in (tau, lam1, gamma):
        arr[deg_uv] = np.inf
    return FaceMetrics(
        a=a,
        b=b,
        c=c,
        tau=tau,
        lambda1=lam1,
        lambda2=np.where(deg_uv, np.nan, lam2),
        isotropy=iso,
        gamma=gamma,
        area_3d=fj.area_3d,
        uv_area=fj.uv_area,
        degenerate_uv_mask=deg_uv,
        degenerate_3d_mask=deg_3d,
        sample_area=float(abs(np.linalg.det(basis))),
        bound_factor=lattice_bound_factor(basis),
    )
