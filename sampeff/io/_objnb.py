"""Compiled byte-level parsers for the ``f`` and ``v``/``vt`` blocks of an OBJ slice.

They accept what the vectorized numpy parsers of :mod:`._obj` accept (plus
``#`` comments after the data) and return ``ok = False`` for anything else,
which sends the slice to the line-by-line parser; they read every byte once
instead of building byte masks.  Numbers are parsed exactly: integers digit
by digit, decimals with Clinger's fast path (a mantissa below 2**53 times or
divided by an exact power of ten up to 1e22 is correctly rounded by one IEEE
operation); the rare decimal outside it (17 significant digits, huge
exponents) is reported back and reparsed by Python's ``float``.  Blocks must
end with a newline (a sentinel: the loops test bytes, not bounds).

The whole-file parsers :func:`scan` and :func:`fill` are C loops
(``sampeff/_native_loops.c``, built with the package; same rules, same
results).  The block parsers :func:`face_block` and :func:`coord_block`, which
the line reader uses for files that are not plain, are compiled by numba at
their first use (``cache=True`` keeps the code on disk): importing this module
imports no numba.
"""

from __future__ import annotations

import numpy as np

from .._native import lib, ptr

__all__ = ["coord_block", "face_block", "scan", "fill"]

_POW10 = np.array([10.0**k for k in range(23)])


def _face_block(buf, n_lines):
    """Corners of the ``n_lines`` ``f`` lines in ``buf``.

    Returns ``(ok, n_corners (n_lines,), v, vt, has_vt)`` with the raw indices
    (1-based or negative); ``vt`` is 0 where ``has_vt`` is False.
    """
    cap = max(3 * n_lines, 16)
    v = np.empty(cap, np.int64)
    vt = np.empty(cap, np.int64)
    has_vt = np.empty(cap, np.bool_)
    n_corners = np.zeros(n_lines, np.int64)
    bad = (False, n_corners, v[:0], vt[:0], has_vt[:0])
    k = 0
    i = 0
    for line in range(n_lines):
        if buf[i] != 102:  # 'f'
            return bad
        i += 1
        count = 0
        with_vt = 0
        while True:
            c = buf[i]
            while c == 32 or c == 9 or c == 13 or c == 11 or c == 12:
                i += 1
                c = buf[i]
            if c == 10:
                i += 1
                break
            if c == 35:  # '#': comment to the end of the line
                while buf[i] != 10:
                    i += 1
                i += 1
                break
            field = 0  # v, vt, vn separated by '/'
            a = 0
            b = 0
            t = False
            while True:
                neg = c == 45
                if neg:
                    i += 1
                    c = buf[i]
                start = i
                x = 0
                while 48 <= c <= 57:
                    x = x * 10 + (c - 48)
                    i += 1
                    c = buf[i]
                if i == start:
                    if field == 1 and c == 47 and not neg:  # v//vn
                        i += 1
                        c = buf[i]
                        field = 2
                        continue
                    return bad
                if i - start > 18:
                    return bad
                if field == 0:
                    a = -x if neg else x
                elif field == 1:
                    b = -x if neg else x
                    t = True
                field += 1
                if c == 47 and field < 3:
                    i += 1
                    c = buf[i]
                    continue
                break
            if not (c == 32 or c == 9 or c == 13 or c == 11 or c == 12 or c == 10 or c == 35):
                return bad
            if a == 0 or (t and b == 0):
                return bad
            if k == cap:
                cap *= 2
                v2, vt2 = np.empty(cap, np.int64), np.empty(cap, np.int64)
                h2 = np.empty(cap, np.bool_)
                v2[:k], vt2[:k], h2[:k] = v[:k], vt[:k], has_vt[:k]
                v, vt, has_vt = v2, vt2, h2
            v[k] = a
            vt[k] = b
            has_vt[k] = t
            k += 1
            count += 1
            with_vt += t
        if count < 3 or (with_vt != 0 and with_vt != count):
            return bad
        n_corners[line] = count
    return True, n_corners, v[:k], vt[:k], has_vt[:k]


def _coord_block(buf, n_lines, skip, width):
    """The first ``width`` numbers of each of the ``n_lines`` ``v``/``vt`` lines in ``buf``.

    ``skip`` is the keyword's length.  Returns ``(ok, values (n_lines, width),
    hard)`` where ``hard`` holds ``(line, column, start, end)`` of the numbers
    to reparse exactly (their ``values`` entry is a placeholder).
    """
    pow10 = _POW10
    out = np.empty((n_lines, width))
    hard = np.empty((16, 4), np.int64)
    n_hard = 0
    i = 0
    for line in range(n_lines):
        i += skip
        col = 0
        while True:
            c = buf[i]
            while c == 32 or c == 9 or c == 13 or c == 11 or c == 12:
                i += 1
                c = buf[i]
            if c == 10 or c == 35 or col == width:  # end, comment, extra values (w, colours)
                while buf[i] != 10:
                    i += 1
                i += 1
                break
            start = i
            ok, value, exact, i = _number(buf, i, pow10)
            if not ok:
                return False, out, hard[:0]
            if exact:
                out[line, col] = value
            else:
                if n_hard == hard.shape[0]:
                    grown = np.empty((2 * n_hard, 4), np.int64)
                    grown[:n_hard] = hard
                    hard = grown
                hard[n_hard, 0] = line
                hard[n_hard, 1] = col
                hard[n_hard, 2] = start
                hard[n_hard, 3] = i
                n_hard += 1
                out[line, col] = 0.0
            col += 1
        if col < width:
            return False, out, hard[:0]
        if line == 255 and n_hard * 16 > 256 * width:  # mostly 17-digit decimals: give up early
            return False, out, hard[:0]
    return True, out, hard[:n_hard]


# --------------------------------------------------------------------------- whole files
#
# ``scan`` and ``fill`` read a whole file (in slices cut at line ends) with the same
# number and index rules as the block kernels above, straight into the final arrays.
# They accept only plain files: ``v``/``vt`` lines, ``f`` lines whose corners all carry
# a ``vt``, comments, blank and ignored statements, ``usemtl``/``mtllib`` (left to
# Python); anything else (``\`` continuations, corners without ``vt``, index 0, a
# token that is not a plain number) returns ``ok = False`` and the file goes to the
# reader of :mod:`._obj`, which also produces the error messages.  They are C loops
# (``sampeff_obj_scan``, ``sampeff_obj_fill`` in ``sampeff/_native_loops.c``).


def _is_blank(c):
    return c == 32 or c == 9 or c == 13 or c == 11 or c == 12


def scan(buf, start, stop, counts, corners):
    """Count the lines of ``buf[start:stop]`` (whole lines) into ``counts``.

    ``counts``: v lines, vt lines, f lines, f corners (only when ``corners``:
    otherwise 3 per f line are assumed, and :func:`fill` says if a polygon
    proves that wrong), u/m lines.  Returns False for a ``\\`` continuation or
    a bare ``v``/``vt``/``f`` keyword line.
    """
    return bool(lib().sampeff_obj_scan(ptr(buf), int(start), int(stop), ptr(counts),
                                       int(bool(corners))))  # fmt: skip


def _number(buf, i, pow10):
    """Parse a decimal at ``buf[i]``: (ok, value, exact, end)."""
    c = buf[i]
    neg = c == 45
    if neg or c == 43:
        i += 1
        c = buf[i]
    m = 0
    e10 = 0
    digits = 0
    exact = True
    point = False
    while True:
        if 48 <= c <= 57:
            digits += 1
            if m < 900719925474099:
                m = m * 10 + (c - 48)
                if point:
                    e10 -= 1
            else:
                exact = exact and c == 48
                if not point:
                    e10 += 1
        elif c == 46 and not point:
            point = True
        else:
            break
        i += 1
        c = buf[i]
    if digits == 0:
        return False, 0.0, False, i
    if c == 101 or c == 69:
        i += 1
        c = buf[i]
        eneg = c == 45
        if eneg or c == 43:
            i += 1
            c = buf[i]
        estart = i
        x = 0
        while 48 <= c <= 57:
            if x < 100000:
                x = x * 10 + (c - 48)
            i += 1
            c = buf[i]
        if i == estart:
            return False, 0.0, False, i
        e10 += -x if eneg else x
    if not (_is_blank(c) or c == 10 or c == 35):
        return False, 0.0, False, i
    if exact and -22 <= e10 <= 22:
        value = m * pow10[e10] if e10 >= 0 else m / pow10[-e10]
        return True, -value if neg else value, True, i
    return True, 0.0, False, i


def fill(buf, start, stop, state, vertices, uv, v_idx, vt_idx, n_corners, special, hard,
         bounds):  # fmt: skip
    """Parse ``buf[start:stop]`` into the arrays sized by :func:`scan`.

    ``state``: v, vt, f, corners and u/m lines so far, hard numbers so far
    (updated).  ``special[k] = (line start, faces before it)`` of each u/m
    line; ``hard[k] = (0 for v / 1 for vt, row, column, start, end)`` of each
    number to reparse exactly (``hard`` may fill up: then ``state[5]`` keeps
    counting and the caller re-runs with room).  ``bounds``: min and max
    0-based v and vt index.  Returns 1 (parsed), 0 (not a plain file) or 2 (more
    corners than ``v_idx`` holds: scan again, counting them).
    """
    return lib().sampeff_obj_fill(
        ptr(buf), int(start), int(stop), ptr(state), ptr(vertices), ptr(uv), ptr(v_idx),
        ptr(vt_idx), v_idx.shape[0], ptr(n_corners), int(n_corners.shape[0] > 0),
        ptr(special), ptr(hard), hard.shape[0], ptr(bounds),
    )  # fmt: skip


def _compile_blocks():
    """Compile the block parsers with numba (at their first use) and publish them."""
    g = globals()
    if not hasattr(g["face_block"], "py_func"):
        from .._backend import njit

        g["_is_blank"] = njit(cache=True, inline="always")(_is_blank)
        g["_number"] = njit(cache=True, inline="always")(_number)
        g["face_block"] = njit(cache=True)(_face_block)
        g["coord_block"] = njit(cache=True)(_coord_block)


def face_block(buf, n_lines):
    """Corners of the ``n_lines`` ``f`` lines in ``buf`` (compiled at the first call).

    Returns ``(ok, n_corners (n_lines,), v, vt, has_vt)`` with the raw indices
    (1-based or negative); ``vt`` is 0 where ``has_vt`` is False.
    """
    _compile_blocks()
    return globals()["face_block"](buf, n_lines)


def coord_block(buf, n_lines, skip, width):
    """The first ``width`` numbers of each of the ``n_lines`` ``v``/``vt`` lines in ``buf``
    (compiled at the first call).

    ``skip`` is the keyword's length.  Returns ``(ok, values (n_lines, width),
    hard)`` where ``hard`` holds ``(line, column, start, end)`` of the numbers
    to reparse exactly (their ``values`` entry is a placeholder).
    """
    _compile_blocks()
    return globals()["coord_block"](buf, n_lines, skip, width)
