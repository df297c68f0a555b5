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

numba is imported only when this module is (files of ``_obj._NUMBA_MIN_BYTES``
and more); ``cache=True`` keeps the compiled code on disk.
"""

from __future__ import annotations

import numpy as np
from .._backend import njit

__all__ = ["coord_block", "face_block", "scan", "fill"]

_POW10 = np.array([10.0**k for k in range(23)])


@njit(cache=True)
def face_block(buf, n_lines):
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


@njit(cache=True)
def coord_block(buf, n_lines, skip, width):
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
# reader of :mod:`._obj`, which also produces the error messages.

#: line kinds (_BARE: a keyword with nothing after it, which the reader reports)
_BARE, _IGNORED, _V, _VT, _F, _SPECIAL = -1, 0, 1, 2, 3, 4


@njit(cache=True, inline="always")
def _is_blank(c):
    return c == 32 or c == 9 or c == 13 or c == 11 or c == 12


@njit(cache=True, inline="always")
def _kind(buf, i):
    """Kind of the line starting at ``i`` (after leading blanks) and where its body starts."""
    while buf[i] == 32 or buf[i] == 9:
        i += 1
    c0 = buf[i]
    if c0 == 118:  # v
        c1 = buf[i + 1]
        if c1 <= 32:
            return (_V if c1 != 10 else _BARE), i + 1
        if c1 == 116 and buf[i + 2] <= 32:
            return (_VT if buf[i + 2] != 10 else _BARE), i + 2
        return _IGNORED, i
    if c0 == 102:  # f
        c1 = buf[i + 1]
        if c1 <= 32:
            return (_F if c1 != 10 else _BARE), i + 1
        return _IGNORED, i
    if c0 == 117 or c0 == 109:  # usemtl, mtllib (and other u/m statements)
        return _SPECIAL, i
    return _IGNORED, i


@njit(cache=True)
def scan(buf, start, stop, counts, corners):
    """Count the lines of ``buf[start:stop]`` (whole lines) into ``counts``.

    ``counts``: v lines, vt lines, f lines, f corners (only when ``corners``:
    otherwise 3 per f line are assumed, and :func:`fill` says if a polygon
    proves that wrong), u/m lines.  Returns False for a ``\\`` continuation or
    a bare ``v``/``vt``/``f`` keyword line.
    """
    i = start
    while i < stop:
        kind, j = _kind(buf, i)
        if kind == _F:
            counts[2] += 1
            if corners:
                n = 0
                prev_blank = True
                while True:
                    c = buf[j]
                    if c == 10 or c == 35:
                        break
                    blank = _is_blank(c)
                    if prev_blank and not blank:
                        n += 1
                    prev_blank = blank
                    j += 1
                counts[3] += n
            else:
                counts[3] += 3
        elif kind == _V:
            counts[0] += 1
        elif kind == _VT:
            counts[1] += 1
        elif kind == _SPECIAL:
            counts[4] += 1
        elif kind == _BARE:
            return False
        while buf[j] != 10:
            j += 1
        if buf[j - 1] == 92 or (buf[j - 1] == 13 and buf[j - 2] == 92):
            return False  # a line continuation
        i = j + 1
    return True


@njit(cache=True, inline="always")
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


@njit(cache=True)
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
    pow10 = _POW10
    i = start
    cap_c = v_idx.shape[0]
    n_v, n_vt, n_f, n_c, n_s, n_h = state[0], state[1], state[2], state[3], state[4], state[5]
    cap_h = hard.shape[0]
    v_lo, v_hi, t_lo, t_hi = bounds[0], bounds[1], bounds[2], bounds[3]
    while i < stop:
        kind, j = _kind(buf, i)
        if kind == _V or kind == _VT:
            width = 3 if kind == _V else 2
            row = n_v if kind == _V else n_vt
            col = 0
            while True:
                c = buf[j]
                while _is_blank(c):
                    j += 1
                    c = buf[j]
                if c == 10 or c == 35 or col == width:
                    break
                ok, value, exact, end = _number(buf, j, pow10)
                if not ok:
                    return 0
                if not exact:
                    if n_h < cap_h:
                        hard[n_h, 0] = kind - _V
                        hard[n_h, 1] = row
                        hard[n_h, 2] = col
                        hard[n_h, 3] = j
                        hard[n_h, 4] = end
                    n_h += 1
                    value = 0.0
                if kind == _V:
                    vertices[row, col] = value
                else:
                    uv[row, col] = value
                col += 1
                j = end
            if col < width:
                return 0
            if kind == _V:
                n_v += 1
            else:
                n_vt += 1
        elif kind == _F:
            count = 0
            while True:
                c = buf[j]
                while _is_blank(c):
                    j += 1
                    c = buf[j]
                if c == 10 or c == 35:
                    break
                field = 0
                a = 0
                b = 0
                while True:  # v/vt[/vn]
                    neg = c == 45
                    if neg:
                        j += 1
                        c = buf[j]
                    s = j
                    x = 0
                    while 48 <= c <= 57:
                        x = x * 10 + (c - 48)
                        j += 1
                        c = buf[j]
                    if j == s or j - s > 18 or (x == 0 and field < 2):
                        return 0
                    if field == 0:
                        a = -x if neg else x
                    elif field == 1:
                        b = -x if neg else x
                    field += 1
                    if c == 47 and field < 3:
                        j += 1
                        c = buf[j]
                        continue
                    break
                if field < 2 or not (_is_blank(c) or c == 10 or c == 35):
                    return 0  # no vt, or a bad token
                if n_c == cap_c:
                    return 2  # more corners than the scan assumed: polygons
                va = a - 1 if a > 0 else a + n_v
                tb = b - 1 if b > 0 else b + n_vt
                v_idx[n_c] = va
                vt_idx[n_c] = tb
                v_lo, v_hi = min(v_lo, va), max(v_hi, va)
                t_lo, t_hi = min(t_lo, tb), max(t_hi, tb)
                n_c += 1
                count += 1
            if count < 3:
                return 0
            if n_corners.shape[0]:
                n_corners[n_f] = count
            n_f += 1
        elif kind == _SPECIAL:
            special[n_s, 0] = j
            special[n_s, 1] = n_f
            n_s += 1
        while buf[j] != 10:
            j += 1
        i = j + 1
    state[0], state[1], state[2], state[3], state[4], state[5] = n_v, n_vt, n_f, n_c, n_s, n_h
    bounds[0], bounds[1], bounds[2], bounds[3] = v_lo, v_hi, t_lo, t_hi
    return 1
