"""CSV text of a float table in ``%.9g``, formatted a whole table at a time with numpy.

:func:`g9_csv_body` gives, byte for byte, ``"".join(",".join("%.9g" % x for x in row) + "\\n" for row in
table)`` with NaN written as an empty field (pandas' ``na_rep``) -- the text :func:`gaitlab.io.atomic.write_csv`
writes -- several times faster than Python's per-value formatting (the id stage's joints.csv has 26 columns per frame,
57 with ``--centres``; formatting them was most of the stage's time).

How: a value whose ``%.9g`` form is plain decimal notation (decimal exponent X = -4 ... 8, the values of gait
tables) gets its 9 significant digits as the correctly rounded ``|x| * 10**(8 - X)``: a product by an exact
power of ten, off the exact product by at most 1.2e-7, so its rounding is certain unless it lies within
:data:`_TIE_MARGIN` of a half-integer.  The digits are looked up four at a time as ASCII bytes of two 64-bit
words, the decimal point or the ``0.000`` head put in by shifts looked up per exponent, the minus sign shifted
in front, and the fields (16 bytes, zeros after the text) copied in order to their offsets in the output, each
over the zero tail of the one before; the separators go in last.  Every other value -- exponent notation, an
uncertain rounding, inf -- is formatted by Python (``"%.9g" % x``, the reference), so the text is the
reference's for every float64.  A zero byte left in the output would show a field not written last over its
bytes: the table then returns ``None`` and the caller formats it value by value.
"""

from __future__ import annotations

import sys

import numpy as np

__all__ = ["g9_csv_body"]

_U = np.uint64
#: Decimal exponents formatted with arrays: ``%.9g`` writes plain decimal notation for -4 <= X < 9.
_X_MIN, _X_MAX = -4, 8
#: Correctly rounded float64 of 10**k, k = -4 ... 9: the exponent's index X + 5 is the number of them <= |x|
#: (0: below 1e-4 or zero, 14: 1e9 and above, inf or NaN: not formatted here).  A value within an ulp of an
#: inexact 10**-k may get the exponent one off; its product then falls outside [1e8, 1e9) and it goes to Python.
_BOUNDS = np.array([float(f"1e{k}") for k in range(_X_MIN, _X_MAX + 2)])
#: Per binary exponent e (the 11 exponent bits of |x|, 2**e <= |x| < 2**(e+1)): F + 5 with F = floor(log10(2**e)),
#: clipped to 0 ... 13.  X is F or F + 1, so X + 5 is this index plus ``|x| >= _BOUNDS[index]`` (= 10**(F + 1)).
_EXP_INDEX = np.clip(np.floor((np.arange(2048) - 1023) * np.log10(2.0)).astype(np.int64) + 1 - _X_MIN, 0,
                     _BOUNDS.size - 1)
#: The product's distance to a half-integer below which its rounding is left to Python (its error <= 1.2e-7).
_TIE_MARGIN = 1e-6
#: The products formatted with arrays, [1e8, 999999999.5], as centre +- half width (exact in float64).
_MID, _HALF = (1e8 + 999_999_999.5) / 2, (999_999_999.5 - 1e8) / 2
#: Bytes of one field in the packing (value; the separator and sign are written after).
_SLOT = 16
#: Values formatted per block (whole rows): the temporaries (256 kB each) stay in the cache and on the heap.
#: Measured on a 57 x 6,789 table: 56-62 ns/value at 2**15 vs 68 at 2**13 with gaitlab's allocator setting
#: (:mod:`gaitlab.allocator`, on in the CLI, batch workers and benchmarks); 77-80 vs 70-73 without it.
_CHUNK = 1 << 15


def _tables() -> dict[str, np.ndarray]:
    """Per exponent index i = X + 5 (0 and 14: not formatted here): the scale 10**(8 - X), the masks of the digits
    before the point (lo, hi words), the head (the point, or ``0.`` and zeros), the shift of the digits after it,
    the digits before the point and the characters a field has beyond its significant digits."""
    n = _X_MAX - _X_MIN + 3
    t: dict[str, np.ndarray] = {k: np.zeros(n, dtype=_U) for k in ("m_lo", "m_hi", "h_lo", "h_hi", "shift")}
    t["scale"], t["before"], t["extra"] = np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    for i in range(1, n - 1):
        x = i - 1 + _X_MIN
        t["scale"][i] = 10.0 ** (8 - x)
        if x >= 0:  # digits 0 ... x, ".", the rest shifted one byte up
            p = x + 1
            mask, head, shift, before, extra = (1 << (8 * p)) - 1, 0x2E << (8 * p), 8, p, 1
        else:  # "0.", -x-1 zeros, the digits
            z = -x - 1
            mask, head, shift, before, extra = 0, int.from_bytes(b"0." + b"0" * z, "little"), 8 * (2 + z), 0, 2 + z
        t["m_lo"][i], t["m_hi"][i] = mask & (2**64 - 1), mask >> 64
        t["h_lo"][i], t["h_hi"][i] = head & (2**64 - 1), head >> 64
        t["shift"][i], t["before"][i], t["extra"][i] = shift, before, extra
    t["nm_lo"], t["nm_hi"] = ~t["m_lo"], ~t["m_hi"]
    t["rshift"] = _U(64) - t["shift"]
    return t


_T = _tables()
#: Masks of the low k bytes, k = 0 ... 16, as (lo, hi) words.
_LEN_LO = np.array([(1 << (8 * min(k, 8))) - 1 for k in range(17)], dtype=_U)
_LEN_HI = np.array([(1 << (8 * max(k - 8, 0))) - 1 for k in range(17)], dtype=_U)


#: ASCII of every 4-digit group 0000 ... 9999 (the first digit in the lowest byte) and its significant digits
#: with trailing zeros dropped (0 for 0000).
_ASCII4 = np.frombuffer(b"".join(f"{k:04d}".encode() + b"\0" * 4 for k in range(10_000)), dtype=_U)
_SIG4 = np.array([len(f"{k:04d}".rstrip("0")) for k in range(10_000)], dtype=np.int8)
#: Significant digits of a 9-digit number whose last five digits are k = 1 ... 99999 (9 minus k's trailing zeros as
#: five digits; 0 for k = 0, where the first four digits decide): always above the 4 of the first four digits.
_SIG5 = np.array([0] + [9 - (len(f"{k:05d}") - len(f"{k:05d}".rstrip("0"))) for k in range(1, 100_000)],
                 dtype=np.int8)


def _digits(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 9 digits of m (int64 in [1e8, 1e9)) as ASCII bytes 0 ... 8 of two words (lo, hi) and the number of
    significant digits (trailing zeros dropped, 1 ... 9)."""
    head = m // 100_000  # digits 1-4
    tail = m - head * 100_000
    mid = tail // 10  # digits 5-8
    last = tail - mid * 10  # digit 9
    lo = _ASCII4[head] | (_ASCII4[mid] << _U(32))
    nsig = np.maximum(_SIG5[tail], _SIG4[head]).astype(np.int64)  # the last five digits' count unless all zero
    return lo, last.astype(_U) + _U(0x30), nsig


def _python_fields(values: np.ndarray) -> list[bytes]:
    """``%.9g`` of each value by Python, without the minus sign (put in front with the others')."""
    return [format(x, ".9g").lstrip("-").encode() for x in values.tolist()]


def g9_csv_body(table: np.ndarray) -> bytes | None:
    """The ``%.9g`` CSV body of a 2-D float table (rows = lines, NaN -> empty field), or None.

    Parameters
    ----------
    table
        (n, m) float64, any units (written as they are).

    Returns
    -------
    bytes or None
        ASCII text, every line ended by ``\\n`` (empty for n == 0); None on a big-endian machine or if the packing
        check fails (the caller's per-value route then writes the table).
    """
    if sys.byteorder != "little":
        return None
    t = np.ascontiguousarray(table, dtype=np.float64)
    n, m = t.shape
    step = max(1, _CHUNK // max(m, 1))
    parts = []
    with np.errstate(all="ignore"):  # inf / nan take Python's route
        for i in range(0, n, step):
            part = _body(t[i:i + step].ravel(), m)
            if part is None:
                return None
            parts.append(part)
    return b"".join(parts)


def _body(v: np.ndarray, m: int) -> bytes | memoryview | None:
    """The fields of ``v`` (whole rows of ``m`` values, flattened), separators and line ends included."""
    if v.size == 0:
        return b""
    a = np.abs(v)
    i0 = _EXP_INDEX[a.view(_U) >> _U(52)]  # from the binary exponent: X + 5 or one less
    i = i0 + (a >= _BOUNDS[i0])
    y = a * _T["scale"][i]
    mant = np.rint(y)
    # 1e8 <= y <= 999999999.5 (the scale is 0 where i is out of range, NaN fails) and a certain rounding
    ok = (np.abs(y - _MID) <= _HALF) & (np.abs(y - mant) < 0.5 - _TIE_MARGIN)
    s_lo, s_hi, nsig = _digits(np.where(ok, mant, 1e8).astype(np.int64))
    # the head (point, or "0." and zeros) | the digits before the point | the digits after it, shifted up
    shift, rshift = _T["shift"][i], _T["rshift"][i]
    u_lo, u_hi = s_lo & _T["nm_lo"][i], s_hi & _T["nm_hi"][i]
    f_lo = _T["h_lo"][i] | (s_lo ^ u_lo) | (u_lo << shift)  # s ^ u: the digits before the point
    f_hi = _T["h_hi"][i] | (s_hi ^ u_hi) | (u_hi << shift) | (u_lo >> rshift)
    before = _T["before"][i]
    length = np.where(nsig > before, nsig + _T["extra"][i], before)
    neg = (v.view(_U) >> _U(63)).astype(np.int64)  # the sign bit (so -0.0 -> "-0", as %g)
    special = np.flatnonzero(~ok)
    if special.size:
        sv = v[special]
        is_zero, is_nan = sv == 0, np.isnan(sv)
        f_lo[special], f_hi[special] = np.where(is_zero, _U(0x30), _U(0)), _U(0)
        length[special] = np.where(is_zero, 1, 0)
        neg[special[is_nan]] = 0
        rest = special[~is_zero & ~is_nan]
        if rest.size:  # exponent notation, uncertain roundings, inf: Python's own formatting
            texts = _python_fields(v[rest])
            if max(len(t) + int(k) for t, k in zip(texts, neg[rest].tolist(), strict=True)) > _SLOT:
                return None
            raw = np.frombuffer(b"".join(s.ljust(_SLOT, b"\0") for s in texts), dtype=_U).reshape(-1, 2)
            f_lo[rest], f_hi[rest] = raw[:, 0], raw[:, 1]
            length[rest] = [len(s) for s in texts]
    slots = np.empty((v.size, 2), dtype=_U)
    np.bitwise_and(f_lo, _LEN_LO[length], out=slots[:, 0])
    np.bitwise_and(f_hi, _LEN_HI[length], out=slots[:, 1])
    width = length + neg + 1
    ends = np.cumsum(width)
    starts = ends - width
    total = int(ends[-1])
    out = np.zeros(total + _SLOT, dtype=np.uint8)
    field = np.dtype((np.void, _SLOT))
    # each field's 16 bytes at its offset (after its minus sign), in order: a later field overwrites the zero tail
    # of the one before; the signs and separators go in after them
    view = np.ndarray(shape=(total + 1,), dtype=field, buffer=out, strides=(1,))
    view[starts + neg] = slots.view(field).ravel()
    out[starts[np.flatnonzero(neg)]] = 0x2D
    out[ends - 1] = 0x2C
    out[ends[m - 1::m] - 1] = 0x0A
    text = out[:total]
    if not text.all():  # a zero byte: a field not written last over its bytes (an ordered copy cannot leave one)
        return None
    return memoryview(text)  # joined into the table's bytes by the caller: one copy, not two
