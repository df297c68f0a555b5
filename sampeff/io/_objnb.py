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
from numba import njit

__all__ = ["coord_block", "face_block"]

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
                    if m < 900719925474099:  # m * 10 + 9 stays below 2**53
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
                return False, out, hard[:0]
            if c == 101 or c == 69:  # exponent
                i += 1
                c = buf[i]
                eneg = c == 45
                if eneg or c == 43:
                    i += 1
                    c = buf[i]
                estart = i
                x = 0
                while 48 <= c <= 57:
                    if x < 100000:  # larger exponents go to the exact parse anyway
                        x = x * 10 + (c - 48)
                    i += 1
                    c = buf[i]
                if i == estart:
                    return False, out, hard[:0]
                e10 += -x if eneg else x
            if not (c == 32 or c == 9 or c == 13 or c == 11 or c == 12 or c == 10 or c == 35):
                return False, out, hard[:0]
            if exact and -22 <= e10 <= 22:
                value = m * pow10[e10] if e10 >= 0 else m / pow10[-e10]
                out[line, col] = -value if neg else value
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
