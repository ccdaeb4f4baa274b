r"""Colour: linear RGB, body colour by SVD, illuminant colour, spectral rendering.

Built on colour-science [1]_ (transfer functions, ColorChecker reflectances, CIE
illuminants, measured camera sensitivities). docs/physics.md §7.6 (dichromatic model) and §8
(body colour by SVD, the paper's eqs. 22–23).

* :func:`linearise` and :func:`normalise_rgb` prepare pixels: the dichromatic model holds
  in **linear** camera RGB only, and the paper compares colours in "unit RGB space".
* :func:`body_colour` estimates the unit body colour of one surface from an ``(m, 3)``
  stack of its pixels: ``method="svd"`` is the paper's uncentred SVD; ``method="robust"``
  drops saturated pixels and trims highlight-contaminated ones so that highlights do not
  tilt the answer. It returns a frozen :class:`BodyColour` with the diagnostics
  σ₂/σ₁ (specular or non-uniform content) and σ₃/σ₁ (departure from the two-colour
  model: clipping, gamma-encoded input, mixed materials) and plain-word flags.
* :func:`illuminant_colour` intersects several surfaces' dichromatic planes.
* :func:`render_camera_rgb` renders reflectance × illuminant × camera sensitivities to
  linear camera RGB (test and synthetic data).

:func:`normalise_rgb` and :func:`angular_error_deg` are pure :mod:`jax.numpy`
(``jit``/``vmap``/``grad``-safe). :func:`linearise`, :func:`body_colour`,
:func:`illuminant_colour` and :func:`render_camera_rgb` are eager NumPy estimators and
data helpers (iterative trimming, colour-science objects): call them outside ``jit``.
Bad input (fewer than 3 pixels, NaN pixels, zero vectors, an unknown method or encoding)
raises :class:`ValueError`; nothing returns a silent NaN.

References
----------
.. [1] T. Mansencal et al., "Colour 0.4.7," colour-science, 2025. [Online]. Available:
   https://www.colour-science.org (doi:10.5281/zenodo.3757045).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import colour as _colour
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from invphys.internal._validation import _concrete, check_finite

__all__ = [
    "linearise",
    "normalise_rgb",
    "BodyColour",
    "body_colour",
    "body_colour_regions",
    "BODY_COLOUR_COLUMNS",
    "illuminant_colour",
    "angular_error_deg",
    "render_camera_rgb",
    "BODY_COLOUR_METHODS",
    "FLAG_CLIPPED",
    "FLAG_TWO_COLOUR",
    "FLAG_SPECULAR",
    "FLAG_NAN_OMITTED",
    "FLAG_NOT_CONVERGED",
]

RGB = Float[ArrayLike, "*batch 3"]
RGBOut = Float[Array, "*batch 3"]
Pixels = Float[ArrayLike, "m 3"]
BatchOut = Float[Array, "*batch"]

#: Methods accepted by :func:`body_colour`.
BODY_COLOUR_METHODS = ("svd", "robust")

#: Flag: some pixels reach the saturation level (clipped channels break the model).
FLAG_CLIPPED = "clipped pixels"
#: Flag: σ₃/σ₁ above ``ratio_31_max`` (clipping, gamma-encoded input, mixed materials).
FLAG_TWO_COLOUR = "departure from the two-colour model"
#: Flag: σ₂/σ₁ above ``ratio_21_max`` (highlights or a non-uniform body colour).
FLAG_SPECULAR = "specular or non-uniform content"
#: Flag: rows with NaN/inf were dropped (``nan_policy="omit"``).
FLAG_NAN_OMITTED = "NaN pixels omitted"
#: Flag: the robust trimming reached ``max_iter`` without a stable pixel set.
FLAG_NOT_CONVERGED = "robust trimming did not converge"

# Median of a Rayleigh distribution (2-D Gaussian distance from a line) in units of σ.
_RAYLEIGH_MEDIAN = float(np.sqrt(2.0 * np.log(2.0)))


# ---------------------------------------------------------------------------------------
# linear RGB
# ---------------------------------------------------------------------------------------


def linearise(rgb: RGB, encoding: str = "sRGB", **kwargs) -> np.ndarray:
    r"""Decode encoded RGB (sRGB by default) to linear RGB with colour-science.

    Parameters
    ----------
    rgb
        Encoded, normalised values in [0, 1] (divide 8-bit values by 255 first),
        any shape. [–]
    encoding
        Name of a transfer function in ``colour.CCTF_DECODINGS`` (``"sRGB"``,
        ``"ITU-R BT.709"``, ``"Gamma 2.2"``, ``"ARRI LogC3"``, ...).
    **kwargs
        Passed to :func:`colour.cctf_decoding` (e.g. ``negative_number_handling``).

    Returns
    -------
    Linear RGB, same shape, NumPy float64. [–]

    Notes
    -----
    For sRGB (IEC 61966-2-1 [1]_): :math:`C = V/12.92` for :math:`V \le 0.04045`, else
    :math:`((V + 0.055)/1.055)^{2.4}`. The dichromatic model (docs/physics.md §7.6) and the SVD
    body colour (§8) hold in linear RGB only: an encoded input bends the pixel line and
    raises σ₃/σ₁. Eager NumPy (not traced).

    References
    ----------
    .. [1] IEC 61966-2-1:1999, Multimedia systems and equipment — Colour measurement and
       management — Part 2-1: Default RGB colour space — sRGB.

    Examples
    --------
    >>> round(float(linearise(0.5)), 6)
    0.214041
    """
    if isinstance(rgb, np.ndarray) and np.issubdtype(rgb.dtype, np.integer):
        raise ValueError(
            f"rgb has integer dtype {rgb.dtype}; give normalised values in [0, 1] "
            "(e.g. rgb / 255 for 8-bit data)"
        )
    names = list(_colour.CCTF_DECODINGS.keys())
    if encoding not in names:
        raise ValueError(
            f"encoding must be a colour-science CCTF decoding name, one of {names}; "
            f"got {encoding!r}"
        )
    a = np.asarray(rgb, dtype=float)
    check_finite(a, "rgb")
    return np.asarray(_colour.cctf_decoding(a, function=encoding, **kwargs), dtype=float)


def normalise_rgb(rgb: RGB) -> RGBOut:
    r"""Scale RGB vectors to unit length (the paper's "unit RGB space").

    Parameters
    ----------
    rgb
        Linear RGB, ``(..., 3)`` (any channel count on the last axis). [camera units]

    Returns
    -------
    :math:`\mathbf{p}/|\mathbf{p}|`, same shape. [–]

    Notes
    -----
    Zero vectors raise :class:`ValueError` on concrete input; inside ``jit`` (no value
    checks) they map to the zero vector (documented mask, finite gradients), never NaN.
    docs/physics.md §8.1.

    References
    ----------
    .. [1] G. J. Klinker, S. A. Shafer and T. Kanade, "The measurement of highlights in
       color images," Int. J. Comput. Vis., vol. 2, pp. 7-32, 1988,
       doi:10.1007/BF00836279.

    Examples
    --------
    >>> import numpy as np
    >>> np.round(np.asarray(normalise_rgb([3.0, 4.0, 0.0])), 6).tolist()
    [0.6, 0.8, 0.0]
    """
    a = _concrete(rgb)
    if a is not None:
        check_finite(a, "rgb")
        if a.ndim == 0:
            raise ValueError("rgb must have a channel axis (shape (..., 3))")
        n_zero = int(np.sum(np.linalg.norm(a, axis=-1) == 0.0))
        if n_zero:
            raise ValueError(f"rgb contains {n_zero} zero vector(s): no colour to normalise")
    x = jnp.asarray(rgb)
    s = jnp.sum(x * x, axis=-1, keepdims=True)
    pos = s > 0.0
    return jnp.where(pos, x / jnp.sqrt(jnp.where(pos, s, 1.0)), 0.0)


def angular_error_deg(a: RGB, b: RGB) -> BatchOut:
    r"""Angle between two colour (or direction) vectors, in degrees.

    Parameters
    ----------
    a, b
        Vectors, ``(..., C)``; broadcast against each other. [any, same for both]

    Returns
    -------
    Angle in [0, 180]. [deg]

    Notes
    -----
    :math:`\theta = \operatorname{atan2}(|\mathbf{a}\times\mathbf{b}|,\ \mathbf{a}\cdot
    \mathbf{b})`, written with Lagrange's identity
    :math:`|\mathbf{a}\times\mathbf{b}|^2 = |\mathbf{a}|^2|\mathbf{b}|^2 -
    (\mathbf{a}\cdot\mathbf{b})^2` evaluated stably (accurate for small angles, any C) —
    the measure docs/physics.md §8.1 uses. Zero vectors raise on concrete input.

    References
    ----------
    .. [1] S. D. Hordley and G. D. Finlayson, "Reevaluation of color constancy algorithm
       performance," J. Opt. Soc. Am. A, vol. 23, no. 5, pp. 1008-1020, 2006,
       doi:10.1364/JOSAA.23.001008.

    Examples
    --------
    >>> round(float(angular_error_deg([1.0, 0.0, 0.0], [1.0, 1.0, 0.0])), 6)
    45.0
    """
    for v, name in ((a, "a"), (b, "b")):
        c = _concrete(v)
        if c is not None:
            check_finite(c, name)
            if c.ndim == 0 or np.any(np.linalg.norm(c, axis=-1) == 0.0):
                raise ValueError(f"{name} must be non-zero vectors (shape (..., C))")
    x = normalise_rgb(a)
    y = normalise_rgb(b)
    nd = max(x.ndim, y.ndim)
    x = jnp.reshape(x, (1,) * (nd - x.ndim) + x.shape)
    y = jnp.reshape(y, (1,) * (nd - y.ndim) + y.shape)
    # |x - y| and |x + y| of unit vectors: θ = 2 atan2(|x - y|, |x + y|) (Kahan), stable.
    d = x - y
    s = x + y
    dn = jnp.sum(d * d, axis=-1)
    sn = jnp.sum(s * s, axis=-1)
    dn_s = jnp.sqrt(jnp.where(dn > 0.0, dn, 1.0))
    sn_s = jnp.sqrt(jnp.where(sn > 0.0, sn, 1.0))
    theta = 2.0 * jnp.arctan2(jnp.where(dn > 0.0, dn_s, 0.0), jnp.where(sn > 0.0, sn_s, 0.0))
    return jnp.degrees(theta)


# ---------------------------------------------------------------------------------------
# body colour by SVD
# ---------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class BodyColour:
    """Result of :func:`body_colour` (immutable).

    Attributes
    ----------
    colour
        Unit body colour :math:`c_b/|c_b|`, sign fixed non-negative, shape ``(3,)``. [–]
    singular_values
        σ₁ ≥ σ₂ ≥ σ₃ of the uncentred SVD of the pixels used. [camera units]
    ratio_21
        σ₂/σ₁: specular content or colour non-uniformity (noise level for a matte,
        uniform patch; *not* a generic error term). [–]
    ratio_31
        σ₃/σ₁: departure from the two-colour model (clipping, gamma-encoded input,
        mixed materials, several illuminants); noise level while the model holds. [–]
    n_used
        Number of pixels the estimate used (after dropping and trimming).
    n_clipped
        Number of input pixels with a channel at or above the saturation level.
    used
        Boolean mask over the input rows: ``True`` where the row was used.
    flags
        Plain-word diagnostics, a tuple of the ``FLAG_*`` strings.
    method
        ``"svd"`` or ``"robust"``.
    """

    colour: np.ndarray
    singular_values: np.ndarray
    ratio_21: float
    ratio_31: float
    n_used: int
    n_clipped: int
    used: np.ndarray
    flags: tuple[str, ...]
    method: str


def _svd(C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Uncentred SVD: singular values and right singular vectors (rows of Vᵀ)."""
    _, s, vt = np.linalg.svd(C, full_matrices=False)
    return s, vt


def _positive_sign(v: np.ndarray) -> np.ndarray:
    return -v if np.sum(v) < 0.0 else v


def _prepare_pixels(pixels, nan_policy: str, name: str = "pixels"):
    C = np.asarray(pixels, dtype=float)
    if C.ndim != 2 or C.shape[1] != 3:
        raise ValueError(f"{name} must have shape (m, 3); got shape {C.shape}")
    if nan_policy not in ("raise", "omit"):
        raise ValueError(f"nan_policy must be 'raise' or 'omit'; got {nan_policy!r}")
    bad = ~np.all(np.isfinite(C), axis=1)
    flags = []
    if np.any(bad):
        rows = np.flatnonzero(bad)
        if nan_policy == "raise":
            shown = ", ".join(str(r) for r in rows[:5]) + (" ..." if rows.size > 5 else "")
            raise ValueError(
                f"{name} has {rows.size} row(s) with NaN or inf (rows {shown}); "
                "clean them or pass nan_policy='omit'"
            )
        flags.append(FLAG_NAN_OMITTED)
    if int(np.sum(~bad)) < 3:
        raise ValueError(
            f"{name} needs at least 3 finite pixels for the SVD; got {int(np.sum(~bad))}"
        )
    return C, ~bad, flags


def body_colour(
    pixels: Pixels,
    method: str = "svd",
    *,
    saturation_level: float | None = 1.0,
    nan_policy: str = "raise",
    ratio_21_max: float = 0.02,
    ratio_31_max: float = 0.02,
    trim_factor: float = 3.0,
    max_iter: int = 50,
) -> BodyColour:
    r"""Unit body colour of one surface from its linear-RGB pixels (paper eqs. 22–23).

    Parameters
    ----------
    pixels
        ``(m, 3)`` linear camera RGB of one surface, m ≥ 3 (decode sRGB first with
        :func:`linearise`). [camera units]
    method
        ``"svd"``: the paper's uncentred SVD of all pixels. ``"robust"``: drop saturated
        pixels, then iteratively trim the pixels off the body-colour line (highlights and
        other outliers) and re-fit (Notes).
    saturation_level
        A pixel with any channel ≥ this value counts as clipped (flagged; dropped by
        ``"robust"``); ``None`` disables the check. [camera units]
    nan_policy
        ``"raise"`` (default): rows with NaN/inf raise :class:`ValueError`; ``"omit"``:
        they are dropped and flagged.
    ratio_21_max
        σ₂/σ₁ above which :data:`FLAG_SPECULAR` is raised. [–]
    ratio_31_max
        σ₃/σ₁ above which :data:`FLAG_TWO_COLOUR` is raised (a few times the noise floor
        of well-exposed data). [–]
    trim_factor
        ``"robust"``: keep pixels whose distance from the current line is at most
        ``trim_factor × (median distance)/0.8326`` (≈ 3.6σ for Gaussian noise). [–]
    max_iter
        ``"robust"``: iteration limit (flag :data:`FLAG_NOT_CONVERGED` when reached).

    Returns
    -------
    A frozen :class:`BodyColour` (``.colour``, ``.singular_values``, ``.ratio_21``,
    ``.ratio_31``, ``.n_used``, ``.flags``, ...).

    Notes
    -----
    Stack the pixels into :math:`C` (m × 3) and take the **uncentred** SVD
    :math:`C = U\Sigma V^\mathsf{T}` (eqs. 22–23; docs/physics.md §8.1). For a matte patch
    :math:`\mathbf{v}_1 = \pm c_b/|c_b|` (the sign is fixed non-negative) and σ₂ is at the
    noise level; highlights (:math:`p = m_b c_b + m_s c_s`) tilt :math:`\mathbf{v}_1`
    towards the illuminant colour.

    ``"robust"`` (docs/physics.md §8.3): (1) drop clipped pixels; (2) start
    from the normalised coordinate-wise median of the unit pixel colours (robust while
    more than half the pixels are highlight-free); (3) compute each pixel's distance
    :math:`d_k = |p_k - (p_k\cdot u)u|` from the line along :math:`u` — for matte pixels
    this is pure noise, of constant scale, for highlight pixels it is
    :math:`m_s|c_{s\perp}|`; (4) keep the pixels with :math:`d_k \le` ``trim_factor`` ×
    median(:math:`d`)/0.8326 (the Rayleigh median, √(2 ln 2) σ ≈ 1.18σ, scaled to σ),
    re-fit :math:`u = \mathbf{v}_1` of the kept pixels, and repeat until the kept set is
    stable. The singular values and ratios are those of the pixels used.

    Clipping: one clipped channel on a *matte* patch keeps the pixels in a plane through
    the body-colour line (it raises σ₂/σ₁); clipped *highlight* pixels leave the
    dichromatic plane and raise σ₃/σ₁. Either way :data:`FLAG_CLIPPED` is raised from the
    saturation level itself. A power-law (gamma) encoding maps a matte line onto a line,
    so σ₃/σ₁ detects encoded input only where highlights are present, and weakly: decode
    first (:func:`linearise`). It needs a
    majority of highlight-free pixels; highlights weaker than the noise stay in and
    cause a tilt below the noise-limited accuracy. Measured on ColorChecker × D65 ×
    Nikon 5100 pixels (tests): plain SVD tilts by degrees with 20 % highlight pixels, the
    robust estimate stays within 0.5°.

    References
    ----------
    .. [1] S. A. Shafer, "Using color to separate reflection components," Color Res.
       Appl., vol. 10, no. 4, pp. 210-218, 1985, doi:10.1002/col.5080100409.
    .. [2] G. J. Klinker, S. A. Shafer and T. Kanade, "The measurement of highlights in
       color images," Int. J. Comput. Vis., vol. 2, pp. 7-32, 1988,
       doi:10.1007/BF00836279.
    .. [3] S. Tominaga and B. A. Wandell, "Standard surface-reflectance model and
       illuminant estimation," J. Opt. Soc. Am. A, vol. 6, no. 4, pp. 576-584, 1989,
       doi:10.1364/JOSAA.6.000576.

    Examples
    --------
    >>> import numpy as np
    >>> c = np.array([0.6, 0.7, 0.3]) / np.linalg.norm([0.6, 0.7, 0.3])
    >>> pix = np.linspace(0.1, 0.9, 20)[:, None] * c
    >>> res = body_colour(pix)
    >>> np.round(res.colour, 6).tolist(), res.n_used, res.flags
    ([0.618853, 0.721995, 0.309426], 20, ())
    """
    if method not in BODY_COLOUR_METHODS:
        raise ValueError(f"method must be one of {BODY_COLOUR_METHODS}; got {method!r}")
    C, finite, flags = _prepare_pixels(pixels, nan_policy)
    clipped = np.zeros(C.shape[0], dtype=bool)
    if saturation_level is not None:
        clipped = finite & np.any(np.where(finite[:, None], C, 0.0) >= saturation_level, axis=1)
    n_clipped = int(np.sum(clipped))
    if n_clipped:
        flags.append(FLAG_CLIPPED)

    if method == "svd":
        used = finite.copy()
    else:
        cand = finite & ~clipped
        if int(np.sum(cand)) < 3:
            raise ValueError(
                f"robust body colour: only {int(np.sum(cand))} unclipped pixel(s) remain "
                f"below saturation_level={saturation_level}; need at least 3"
            )
        P = C[cand]
        norms = np.linalg.norm(P, axis=1)
        nz = norms > 0.0
        u = np.median(P[nz] / norms[nz, None], axis=0) if np.any(nz) else np.ones(3)
        u = u / np.linalg.norm(u)
        keep = np.ones(P.shape[0], dtype=bool)
        converged = False
        for _ in range(int(max_iter)):
            d = np.linalg.norm(P - (P @ u)[:, None] * u[None, :], axis=1)
            scale = np.median(d[keep]) / _RAYLEIGH_MEDIAN
            new_keep = d <= trim_factor * scale if scale > 0.0 else d <= 0.0
            if int(np.sum(new_keep)) < 3:  # cannot trim further: keep the previous set
                new_keep = keep
            _, vt = _svd(P[new_keep])
            u = _positive_sign(vt[0])
            if np.array_equal(new_keep, keep):
                converged = True
                break
            keep = new_keep
        if not converged:
            flags.append(FLAG_NOT_CONVERGED)
        used = np.zeros(C.shape[0], dtype=bool)
        used[np.flatnonzero(cand)[keep]] = True

    s, vt = _svd(C[used])
    colour_vec = _positive_sign(vt[0])
    s1 = float(s[0])
    r21 = float(s[1] / s1) if s1 > 0 else float("inf")
    r31 = float(s[2] / s1) if s1 > 0 else float("inf")
    if s1 == 0.0:
        raise ValueError("pixels are all zero: no body colour to estimate")
    if r21 > ratio_21_max:
        flags.append(FLAG_SPECULAR)
    if r31 > ratio_31_max:
        flags.append(FLAG_TWO_COLOUR)
    return BodyColour(
        colour=colour_vec,
        singular_values=s,
        ratio_21=r21,
        ratio_31=r31,
        n_used=int(np.sum(used)),
        n_clipped=n_clipped,
        used=used,
        flags=tuple(flags),
        method=method,
    )


#: Columns of :func:`body_colour_regions`'s table (the paper's Table format plus the checks).
BODY_COLOUR_COLUMNS = (
    "region",
    "method",
    "r",
    "g",
    "b",
    "ratio_21",
    "ratio_31",
    "n_pixels",
    "n_used",
    "n_clipped",
    "flags",
)


def body_colour_regions(
    pixels: Pixels,
    labels: ArrayLike,
    methods: Sequence[str] = BODY_COLOUR_METHODS,
    *,
    saturated: ArrayLike | None = None,
    min_pixels: int = 3,
    **kwargs,
) -> list[dict]:
    """Body colour (eqs. 22–23) of every labelled region, by each method.

    Parameters
    ----------
    pixels
        ``(m, 3)`` linear RGB (e.g. every pixel and frame of a stack, flattened), NaN =
        missing. [camera units]
    labels
        ``(m,)`` integer region of each row; 0 (and negative) = no region.
    methods
        Any of :data:`BODY_COLOUR_METHODS` (default both: plain and robust SVD).
    saturated
        ``(m,)`` bool: rows clipped in the raw data. They count in ``n_clipped`` and are
        handed to :func:`body_colour` above its ``saturation_level`` so that ``"robust"``
        ``"robust"`` drops them (``"svd"`` keeps every row, as the paper); ``None``:
        :func:`body_colour`'s own ``saturation_level`` check.
    min_pixels
        Regions with fewer finite rows are reported with NaN colour and the flag
        ``"too few pixels"``.
    **kwargs
        Passed to :func:`body_colour` (``ratio_21_max``, ``trim_factor``, ...).

    Returns
    -------
    list of dict
        One row per (region, method) with the keys :data:`BODY_COLOUR_COLUMNS`: the unit
        colour ``r, g, b``, σ₂/σ₁, σ₃/σ₁, pixel counts and the flags joined by ``"; "``.
    """
    P = np.asarray(pixels, dtype=float)
    lab = np.asarray(labels)
    if P.ndim != 2 or P.shape[1] != 3 or lab.shape != (P.shape[0],):
        raise ValueError(f"pixels must be (m, 3) and labels (m,); got {P.shape} and {lab.shape}")
    if lab.dtype.kind not in "iu":
        raise ValueError(f"labels must be integers; got dtype {lab.dtype}")
    sat = None if saturated is None else np.asarray(saturated, bool)
    level = kwargs.pop("saturation_level", 1.0)
    rows = []
    for r in np.unique(lab[lab > 0]):
        sel = lab == r
        C = P[sel]
        clipped = None if sat is None else sat[sel]
        for method in methods:
            X = C
            if clipped is not None and method == "robust":  # clipped in the raw data: dropped
                X = np.where(clipped[:, None], np.nan, C)
            finite = np.all(np.isfinite(X), axis=1)
            row = {"region": int(r), "method": method, "n_pixels": int(sel.sum())}
            if int(finite.sum()) < max(min_pixels, 3):
                row.update(r=np.nan, g=np.nan, b=np.nan, ratio_21=np.nan, ratio_31=np.nan,
                           n_used=0, n_clipped=0, flags="too few pixels")  # fmt: skip
            else:
                lvl = level if clipped is None else None
                res = body_colour(X, method, nan_policy="omit", saturation_level=lvl, **kwargs)
                n_clip = res.n_clipped if clipped is None else int(clipped.sum())
                flags = list(res.flags)
                if n_clip and FLAG_CLIPPED not in flags:
                    flags.insert(0, FLAG_CLIPPED)
                row.update(
                    r=float(res.colour[0]),
                    g=float(res.colour[1]),
                    b=float(res.colour[2]),
                    ratio_21=res.ratio_21,
                    ratio_31=res.ratio_31,
                    n_used=res.n_used,
                    n_clipped=n_clip,
                    flags="; ".join(flags),
                )
            rows.append({k: row[k] for k in BODY_COLOUR_COLUMNS})
    return rows


def illuminant_colour(
    pixel_stacks: Sequence[Pixels],
    *,
    saturation_level: float | None = 1.0,
    nan_policy: str = "raise",
) -> np.ndarray:
    r"""Illuminant colour as the intersection of several surfaces' dichromatic planes.

    Parameters
    ----------
    pixel_stacks
        Two or more ``(m_k, 3)`` linear-RGB stacks, one per surface, each with highlights
        (a matte surface spans only a line, not a plane). [camera units]
    saturation_level
        Pixels with a channel ≥ this value are dropped; ``None`` keeps all. [camera units]
    nan_policy
        ``"raise"`` or ``"omit"`` (as :func:`body_colour`).

    Returns
    -------
    Unit illuminant colour :math:`c_s/|c_s|`, non-negative sign, shape ``(3,)``. [–]

    Notes
    -----
    Under the neutral-interface assumption every surface's pixels lie in the plane
    spanned by its :math:`c_b` and the common :math:`c_s` (Shafer 1985 [1]_; docs/physics.md §8.4);
    the plane's normal is the third right singular vector :math:`\mathbf{v}_3` of the
    uncentred SVD (§8). :math:`c_s` is orthogonal to every normal: for two surfaces
    :math:`c_s \propto \mathbf{n}_1\times\mathbf{n}_2`; for more, the least-squares
    direction minimising :math:`\sum_k(\mathbf{n}_k\cdot c_s)^2`, i.e. the last right
    singular vector of the stacked normals [2]_. Raises :class:`ValueError` when the planes
    coincide (surfaces of the same body colour give no intersection).

    References
    ----------
    .. [1] S. A. Shafer, "Using color to separate reflection components," Color Res.
       Appl., vol. 10, no. 4, pp. 210-218, 1985, doi:10.1002/col.5080100409.
    .. [2] S. Tominaga and B. A. Wandell, "Standard surface-reflectance model and
       illuminant estimation," J. Opt. Soc. Am. A, vol. 6, no. 4, pp. 576-584, 1989,
       doi:10.1364/JOSAA.6.000576.

    Examples
    --------
    >>> import numpy as np
    >>> cs = np.array([1.0, 1.0, 1.0]) / np.sqrt(3.0)
    >>> mb, ms = np.meshgrid(np.linspace(0.1, 1, 5), np.linspace(0, 0.5, 4))
    >>> a = mb.reshape(-1, 1) * [0.8, 0.5, 0.2] + ms.reshape(-1, 1) * cs
    >>> b = mb.reshape(-1, 1) * [0.2, 0.3, 0.9] + ms.reshape(-1, 1) * cs
    >>> np.round(illuminant_colour([a, b]), 6).tolist()
    [0.57735, 0.57735, 0.57735]
    """
    if isinstance(pixel_stacks, Mapping):
        pixel_stacks = list(pixel_stacks.values())
    stacks = list(pixel_stacks)
    if len(stacks) < 2:
        raise ValueError(f"illuminant_colour needs at least 2 surfaces; got {len(stacks)}")
    normals = []
    for k, stack in enumerate(stacks):
        C, finite, _ = _prepare_pixels(stack, nan_policy, name=f"pixel_stacks[{k}]")
        keep = finite.copy()
        if saturation_level is not None:
            keep &= ~np.any(np.where(finite[:, None], C, 0.0) >= saturation_level, axis=1)
        if int(np.sum(keep)) < 3:
            raise ValueError(f"pixel_stacks[{k}] has fewer than 3 unclipped finite pixels")
        _, vt = _svd(C[keep])
        normals.append(vt[2])
    N = np.stack(normals)
    _, s, vt = np.linalg.svd(N, full_matrices=True)  # vt[-1]: the null direction
    if s[1] < 1e-6 * s[0]:
        raise ValueError(
            "the surfaces' dichromatic planes coincide (same body colour?): "
            "their intersection, the illuminant colour, is undetermined"
        )
    return _positive_sign(vt[-1])


# ---------------------------------------------------------------------------------------
# spectral rendering
# ---------------------------------------------------------------------------------------


def _values_on(sd, wavelengths: np.ndarray, name: str) -> np.ndarray:
    lo, hi = float(np.min(sd.wavelengths)), float(np.max(sd.wavelengths))
    if wavelengths[0] < lo - 1e-9 or wavelengths[-1] > hi + 1e-9:
        raise ValueError(
            f"{name} covers {lo:g}-{hi:g} nm but the camera needs "
            f"{wavelengths[0]:g}-{wavelengths[-1]:g} nm (no extrapolation)"
        )
    return np.asarray(sd[wavelengths], dtype=float)


def render_camera_rgb(
    reflectance_sd,
    illuminant_sd,
    camera_sensitivities,
    *,
    normalise: bool = True,
) -> np.ndarray:
    r"""Linear camera RGB of reflectance spectra under an illuminant (spectral rendering).

    Parameters
    ----------
    reflectance_sd
        A :class:`colour.SpectralDistribution` of reflectance (0–1), a sequence or mapping
        of them (e.g. ``colour.SDS_COLOURCHECKERS['ColorChecker N Ohta']``), or ``None``
        for the perfect reflecting diffuser (reflectance 1: the camera colour of the
        illuminant, :math:`c_s`). [–]
    illuminant_sd
        :class:`colour.SpectralDistribution` of the illuminant's relative spectral power
        (e.g. ``colour.SDS_ILLUMINANTS['D65']``). [relative]
    camera_sensitivities
        :class:`colour.characterisation.RGB_CameraSensitivities` (e.g.
        ``colour.MSDS_CAMERA_SENSITIVITIES['Nikon 5100 (NPL)']``). [relative]
    normalise
        If ``True`` (default) scale so that the perfect reflector's largest channel is 1
        (a camera exposed for white); else the raw sums.

    Returns
    -------
    Linear camera RGB, ``(3,)`` for one spectrum, ``(n, 3)`` for n. [–, or raw sums]

    Notes
    -----
    .. math:: p_k = \sum_\lambda R(\lambda)\,E(\lambda)\,S_k(\lambda)\,\Delta\lambda

    on the camera's wavelength grid (reflectance and illuminant interpolated by
    colour-science; no extrapolation: a spectrum that does not cover the camera's range
    raises). The camera data are the NPL measurements of Darrodi et al. [1]_; the
    ColorChecker reflectances and CIE illuminants are those shipped with colour-science
    [2]_. This is the forward model of the dichromatic body colour
    :math:`c_b` (:math:`R` = the body reflectance) and of :math:`c_s` (``None``).

    References
    ----------
    .. [1] M. M. Darrodi, G. Finlayson, T. Goodman and M. Mackiewicz, "Reference data set
       for camera spectral sensitivity estimation," J. Opt. Soc. Am. A, vol. 32, no. 3,
       pp. 381-391, 2015, doi:10.1364/JOSAA.32.000381.
    .. [2] T. Mansencal et al., "Colour," colour-science, doi:10.5281/zenodo.3757045.

    Examples
    --------
    >>> import colour
    >>> cam = colour.MSDS_CAMERA_SENSITIVITIES["Nikon 5100 (NPL)"]
    >>> white = render_camera_rgb(None, colour.SDS_ILLUMINANTS["D65"], cam)
    >>> round(float(white.max()), 6)
    1.0
    """
    wl = np.asarray(camera_sensitivities.wavelengths, dtype=float)
    S = np.asarray(camera_sensitivities.values, dtype=float)  # (n_wl, 3)
    if S.ndim != 2 or S.shape[0] != wl.size:
        raise ValueError("camera_sensitivities must be a multi-spectral distribution (n_wl, C)")
    E = _values_on(illuminant_sd, wl, "illuminant_sd")
    dl = np.gradient(wl)
    white = (E * dl) @ S
    single = reflectance_sd is None or isinstance(reflectance_sd, _colour.SpectralDistribution)
    if reflectance_sd is None:
        R = np.ones((1, wl.size))
    else:
        if isinstance(reflectance_sd, Mapping):
            sds = list(reflectance_sd.values())
        elif single:
            sds = [reflectance_sd]
        else:
            sds = list(reflectance_sd)
        R = np.stack([_values_on(sd, wl, "reflectance_sd") for sd in sds])
    rgb = (R * (E * dl)[None, :]) @ S
    if normalise:
        rgb = rgb / np.max(white)
    return rgb[0] if single else rgb
