"""Fixed regions (section 2.5, ``Status``): a region spec -> a boolean mask over the nodes; the
spec's grammar is :mod:`dynnet.regions`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dynnet import regions
from dynnet.errors import InputError, require
from dynnet.meshes._inputs import _points

FixedSpec = str | Sequence[str] | np.ndarray | Sequence[int] | Sequence[bool]


def fixed_mask(points: np.ndarray, spec: FixedSpec) -> np.ndarray:
    """Which points are fixed (``Status = 0``, section 2.5), from a region spec.

    Parameters
    ----------
    points : (n, 3) float
        World coordinates (after placement).
    spec : str, list of str, (n,) bool or (k,) int
        ``"all"``; ``"none"``; a half-space ``"<axis> <op> <number>"`` with axis x, y or z and op
        one of ``< <= > >=`` (parsed with a regular expression, never evaluated; compared
        exactly, without tolerance); a list of half-spaces (a point is fixed when it lies in any);
        a boolean mask of shape (n,); or an array of node indices in ``[0, n)``.

    Returns
    -------
    (n,) bool
        True where the point is fixed.

    Raises
    ------
    InputError
        Naming the spec and the accepted forms.

    Examples
    --------
    >>> p = [[0, 0, -1], [0, 0, 0], [0, 0, 2]]
    >>> fixed_mask(p, "z >= 0")
    array([False,  True,  True])
    >>> fixed_mask(p, ["z<0", "z > 1.5"])
    array([ True, False,  True])
    >>> fixed_mask(p, [0, 2]).tolist(), fixed_mask(p, "none").any()
    ([True, False, True], np.False_)
    >>> fixed_mask(p, "__import__('os')")
    Traceback (most recent call last):
    ...
    dynnet.errors.InputError: fixed = "__import__('os')": not a valid fixed region; accepted: ...
    """
    pts = _points(points)
    n = len(pts)
    if isinstance(spec, str):
        word = spec.strip().lower()
        if word == "all":
            return np.ones(n, dtype=bool)
        if word == "none":
            return np.zeros(n, dtype=bool)
        axis, op, value = regions.parse_half_space(spec)
        coord = pts[:, axis]
        if op == "<":
            return coord < value
        if op == "<=":
            return coord <= value
        if op == ">":
            return coord > value
        return coord >= value
    if isinstance(spec, (list, tuple)) and spec and all(isinstance(s, str) for s in spec):
        mask = np.zeros(n, dtype=bool)
        for s in spec:
            require(s.strip().lower() not in ("all", "none"), "fixed", spec,
                    f"a list holds half-spaces only; accepted: {regions.ACCEPTED}")  # fmt: skip
            mask |= fixed_mask(pts, s)
        return mask
    if isinstance(spec, (list, tuple)) and len(spec) == 0:
        return np.zeros(n, dtype=bool)
    if isinstance(spec, (np.ndarray, list, tuple)):
        try:
            arr = np.asarray(spec)
        except (TypeError, ValueError):
            arr = np.asarray([], dtype=object)
        if arr.dtype == bool:
            require(arr.shape == (n,), "fixed", f"boolean mask of shape {arr.shape}",
                    f"must have shape ({n},), one per node; accepted: "
                    f"{regions.ACCEPTED}")  # fmt: skip
            return arr.copy()
        if np.issubdtype(arr.dtype, np.integer) and arr.ndim == 1:
            require(bool(((arr >= 0) & (arr < n)).all()), "fixed", f"indices {arr.tolist()[:8]}",
                    f"node indices must lie in [0, {n})")  # fmt: skip
            mask = np.zeros(n, dtype=bool)
            mask[arr] = True
            return mask
    raise InputError(f"fixed = {spec!r}: not a valid fixed region; accepted: {regions.ACCEPTED}")
