"""The arithmetic of a model file (docs/model-format.md), evaluated in Python.

`evaluate(doc, rows)` runs a model document (the parsed JSON the exporter writes) on input
vectors and returns the network outputs as exact Fractions.  Values are held as integer
codes on a common power-of-two grid per layer (Python integers in numpy object arrays), so
dense layers, every rounding and overflow mode, relu, hard_tanh and linear/quantize casts
are computed exactly, including per-element formats (a list of formats, one per element,
where a 0-bit format is a constant-zero element).  tanh and sigmoid (table entries and the
exact function) go through float64 before their cast: exact except for inputs whose
function value lies within float64's error of a rounding boundary.  argmax is exact;
softmax follows hls4ml's fixed-point tables, sum and products exactly, its table entries
computed in binary32 with the C library's expf (as hls4ml's C simulation and mlp2rtl do).

Standard library and numpy.
"""

import math
from fractions import Fraction

from .core import ExportError, parse_fmt, parse_quant


def _np():
    import numpy as np
    return np


def _elements(q, n):
    return list(q) if isinstance(q, list) else [q] * n


def _value_codes(v, frac):
    """Exact integer codes of Fractions v on the grid 2^-frac (ValueError if off it)."""
    out = []
    for x in v:
        s = Fraction(x) * (Fraction(2) ** frac)
        if s.denominator != 1:
            raise ValueError(x)
        out.append(int(s))
    return out


def _frac_of(values):
    """The smallest frac such that every Fraction lies on the grid 2^-frac (at least 0)."""
    f = 0
    for v in values:
        d = Fraction(v).denominator
        k = d.bit_length() - 1
        if d != 1 << k:
            raise ExportError("value %s is not a dyadic rational" % v)
        f = max(f, k)
    return f


def _round_shift(V, sh, mode):
    """Integer array V divided by 2^sh (sh > 0), rounded with `mode`."""
    np = _np()
    d = 1 << sh
    q = V // d
    r = V - q * d
    two_r = 2 * r
    neg = V < 0
    if mode == "trn":
        up = np.zeros(V.shape, dtype=bool)
    elif mode == "trn_zero":
        up = (r != 0) & neg
    elif mode == "rnd":
        up = two_r >= d
    elif mode == "rnd_zero":
        up = (two_r > d) | ((two_r == d) & neg)
    elif mode == "rnd_inf":
        up = (two_r > d) | ((two_r == d) & ~neg)
    elif mode == "rnd_min_inf":
        up = two_r > d
    elif mode == "rnd_conv":
        odd = (q % 2) != 0
        up = (two_r > d) | ((two_r == d) & odd)
    else:
        raise ExportError("unknown rounding mode %r" % mode)
    return q + up.astype(object)


def _overflow(c, f):
    """Codes c fitted into format f's range with its overflow mode."""
    np = _np()
    lo, hi = f.min_code, f.max_code
    if f.overflow == "wrap":
        span = 1 << f.bits
        return ((c - lo) % span) + lo
    out_of = (c < lo) | (c > hi)
    if f.overflow == "sat_zero":
        return np.where(out_of, 0, c).astype(object)
    if f.overflow == "sat_sym" and f.signed:
        lo = -hi
    return np.minimum(np.maximum(c, lo), hi).astype(object)


def cast_codes(V, S, f):
    """cast_f of the values V / 2^S (an integer column): the codes of f (value code / 2^frac)."""
    np = _np()
    if f.bits == 0:
        return np.zeros(V.shape, dtype=object)
    sh = S - f.frac
    if sh <= 0:
        c = V * (1 << -sh)
    else:
        c = _round_shift(V, sh, f.rounding)
    return _overflow(c, f)


class Values:
    """A batch of vectors: integer codes V [n][m] (object array) on the grid 2^-S."""

    def __init__(self, V, S):
        self.V, self.S = V, S

    @staticmethod
    def from_columns(codes, fracs):
        """Columns of codes, column e on the grid 2^-fracs[e]: one common grid."""
        np = _np()
        S = max(fracs) if fracs else 0
        n = len(codes[0]) if codes else 0
        V = np.empty((n, len(codes)), dtype=object)
        for e, (c, fr) in enumerate(zip(codes, fracs)):
            V[:, e] = c * (1 << (S - fr))
        return Values(V, S)

    def fractions(self):
        d = 1 << self.S if self.S >= 0 else None
        out = []
        for row in self.V.tolist():
            if d is not None:
                out.append([Fraction(int(v), d) for v in row])
            else:
                out.append([Fraction(int(v) * (1 << -self.S)) for v in row])
        return out

    def floats(self):
        np = _np()
        return np.array([[float(v) for v in row] for row in self.fractions()],
                        dtype=np.float64).reshape(self.V.shape)


def cast(vals, q):
    """Values cast to a format (every element) or a list of formats (one per element)."""
    np = _np()
    m = vals.V.shape[1]
    fmts = q if isinstance(q, list) else [q] * m
    if len(fmts) != m:
        raise ExportError("%d formats for %d elements" % (len(fmts), m))
    cols, fracs = [], []
    for e, f in enumerate(fmts):
        cols.append(cast_codes(vals.V[:, e], vals.S, f))
        fracs.append(f.frac if f.bits > 0 else 0)
    return Values.from_columns(cols, fracs)


def _unify(vals, S):
    """The same values on the finer grid 2^-S (S >= vals.S)."""
    if S == vals.S:
        return vals
    return Values(vals.V * (1 << (S - vals.S)), S)


def _parse_numbers(v, where):
    return [Fraction(str(x)) if not isinstance(x, Fraction) else x for x in v]


def _dense(vals, L, where):
    np = _np()
    kernel = [_parse_numbers(row, where) for row in L["kernel"]] if "kernel" in L else None
    if kernel is None:
        wq = parse_fmt(L["weight_quant"], where)
        kernel = [[Fraction(c, 1) / (Fraction(2) ** wq.frac) for c in row] for row in L["kernel_raw"]]
    units = int(L["units"])
    bias = None
    if "bias" in L:
        bias = _parse_numbers(L["bias"], where)
    elif "bias_raw" in L:
        bq = parse_fmt(L["bias_quant"], where)
        bias = [Fraction(c) / (Fraction(2) ** bq.frac) for c in L["bias_raw"]]
    if len(kernel) != vals.V.shape[1]:
        raise ExportError("%s: %d kernel rows for %d inputs" % (where, len(kernel), vals.V.shape[1]))
    Sw = _frac_of([v for row in kernel for v in row])
    W = np.array([_value_codes(row, Sw) for row in kernel], dtype=object).reshape(len(kernel), units)
    accum = L.get("accum_quant", "auto")
    Sp = vals.S + Sw  # the grid of the products
    if accum in (None, "auto"):
        acc = Values(vals.V.dot(W), Sp)
        if bias is not None:
            Sb = _frac_of(bias)
            S = max(Sp, Sb)
            acc = _unify(acc, S)
            acc.V = acc.V + np.array(_value_codes(bias, S), dtype=object)[None, :]
    else:
        A = parse_fmt(accum, where + " accum_quant")
        # cast_A of every product (trn toward -inf onto A's grid), of the bias, then wrap_A
        prods = vals.V[:, :, None] * W[None, :, :]
        sh = Sp - A.frac
        if sh > 0:
            prods = prods // (1 << sh)
        else:
            prods = prods * (1 << -sh)
        s = prods.sum(axis=1)
        if bias is not None:
            Sb = _frac_of(bias)
            bcodes = np.array(_value_codes(bias, Sb), dtype=object)
            shb = Sb - A.frac
            bcodes = bcodes // (1 << shb) if shb > 0 else bcodes * (1 << -shb)
            s = s + bcodes[None, :]
        span = 1 << A.bits
        lo = A.min_code
        s = ((s - lo) % span) + lo
        acc = Values(s, A.frac)
    if "result_quant" in L:
        acc = cast(acc, parse_quant(L["result_quant"], where + " result_quant", units))
    return acc


def _table_spec(t):
    if t == "hls4ml":
        t = {}
    return t


def _func(kind, x):
    if kind == "tanh":
        return math.tanh(x)
    if x >= 0:
        return 1.0 / (1.0 + math.exp(-x))
    e = math.exp(x)
    return e / (1.0 + e)


def _float_cast(vals_float, q, m):
    """Float values (exact binary) cast with a format (or a list): Values."""
    np = _np()
    # the float64 values are exact dyadic rationals: put them on a common grid first
    fr = [[Fraction(float(v)) for v in row] for row in vals_float.tolist()]
    S = _frac_of([v for row in fr for v in row]) if fr else 0
    V = np.array([[int(v * (1 << S)) for v in row] for row in fr], dtype=object).reshape(
        len(fr), m)
    return cast(Values(V, S), q)


def _tanh_sigmoid(vals, L, where):
    np = _np()
    kind = L["type"]
    m = vals.V.shape[1]
    q = parse_quant(L["quant"], where + " quant", m)
    x = vals.floats()
    if "table" in L and L["table"] is not None:
        t = _table_spec(L["table"])
        N = int(t.get("size", 1024))
        R = Fraction(str(t.get("range", 4.0 if kind == "tanh" else 8.0)))
        T = parse_fmt(t.get("quant", "Q18.8"), where + " table quant")
        ent = np.array([[_func(kind, float(2 * R * (k - N // 2) / N)) for k in range(N)]],
                       dtype=np.float64)
        table = _float_cast(ent, T, N).fractions()[0]
        # index = clamp(trunc_toward_zero(x * N / (2R)) + N/2, 0, N-1), x * N/(2R) exact
        scale = Fraction(N) / (2 * R)
        out = []
        for row in vals.fractions():
            r = []
            for v in row:
                s = v * scale
                k = int(s)  # toward zero
                k = min(max(k + N // 2, 0), N - 1)
                r.append(float(table[k]))
            out.append(r)
        y = np.array(out, dtype=np.float64).reshape(x.shape)
    else:
        y = np.vectorize(lambda v: _func(kind, v))(x) if x.size else x
    return _float_cast(y, q, m)


# --------------------------------------------------------------------------
# the formats along the network (the softmax needs its input's format)
# --------------------------------------------------------------------------

def _auto_accum(L, in_fmts, where):
    """The exact (`auto`) accumulator format of dense layer L fed by the formats in_fmts
    (one per input element): docs/model-format.md, dense."""
    from .core import Fmt
    wq = parse_fmt(L["weight_quant"], where + " weight_quant")
    kernel = [_parse_numbers(row, where) for row in L["kernel"]] if "kernel" in L else \
        [[Fraction(c) / (Fraction(2) ** wq.frac) for c in row] for row in L["kernel_raw"]]
    has_bias = "bias" in L or "bias_raw" in L
    if "bias" in L:
        bias = _parse_numbers(L["bias"], where)
    elif "bias_raw" in L:
        bq = parse_fmt(L["bias_quant"], where)
        bias = [Fraction(c) / (Fraction(2) ** bq.frac) for c in L["bias_raw"]]
    live = [f for f in in_fmts if f.bits > 0]
    F = wq.frac + max((f.frac for f in live), default=0)
    if has_bias:
        F = max(F, parse_fmt(L["bias_quant"], where + " bias_quant").frac)
    need = Fraction(0)
    for j in range(int(L["units"])):
        lo = hi = bias[j] if has_bias else Fraction(0)
        for i, f in enumerate(in_fmts):
            if f.bits == 0:
                continue
            a = kernel[i][j] * f.code_value(f.min_code)
            b = kernel[i][j] * f.code_value(f.max_code)
            lo += min(a, b)
            hi += max(a, b)
        need = max(need, -lo, hi + Fraction(2) ** -F)
    e = 0
    while Fraction(2) ** e < need:
        e += 1
    while e > -200 and Fraction(2) ** (e - 1) >= need:
        e -= 1
    bits = max(e + 1 + F, 1)
    return Fmt("auto", bits, bits - F, True)


def _one_format(fmts, where):
    """The one format of a vector (a list of equal formats is that format)."""
    if not isinstance(fmts, list):
        return fmts
    texts = {str(f.text) for f in fmts}
    if len(texts) != 1:
        raise ExportError("%s: its input has one format per element; a softmax takes one "
                          "format" % where)
    return fmts[0]


# --------------------------------------------------------------------------
# argmax and softmax (hls4ml 1.3.0's nnet::softmax, latency and stable)
# --------------------------------------------------------------------------

SOFTMAX_TYPE = "ap_fixed<18,8,AP_RND,AP_SAT>"  # the default of its four inner formats


def _argmax(vals):
    np = _np()
    out = np.empty((vals.V.shape[0], 1), dtype=object)
    for r, row in enumerate(vals.V.tolist()):
        best = 0
        for k, v in enumerate(row):
            if v > row[best]:
                best = k
        out[r, 0] = best
    return Values(out, 0)


def _expf():
    """The C library's binary32 exp (what hls4ml's C simulation calls), or None."""
    import ctypes
    import ctypes.util
    try:
        libm = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")
        f = libm.expf
    except (OSError, AttributeError):
        return None
    f.restype, f.argtypes = ctypes.c_float, [ctypes.c_float]
    return f


def _f32_code(x, f):
    """cast_f of a binary32 value x (its exact value; +-inf as +-2^128): f's code."""
    np = _np()
    if math.isinf(x):
        v = Fraction(2) ** 128 * (1 if x > 0 else -1)
    else:
        v = Fraction(float(x))
    k = v.denominator.bit_length() - 1
    return int(cast_codes(np.array([v.numerator], dtype=object), k, f)[0])


def _top(c, f, k):
    """The unsigned number of the k most significant bits of code c in f's width."""
    return (c % (1 << f.bits)) >> (f.bits - k)


def _val_top(j, f, k):
    """The value of f whose code has j in its k most significant bits, zeros below."""
    c = j << (f.bits - k)
    if f.signed and c >= 1 << (f.bits - 1):
        c -= 1 << f.bits
    return f.code_value(c)


def _log2_size(n, where, what, bound_fmt):
    if isinstance(n, bool) or not isinstance(n, int) or n < 2 or n > 65536 or n & (n - 1):
        raise ExportError("%s %s: %r is not a power of two from 2 to 65536" % (where, what, n))
    k = n.bit_length() - 1
    if k > bound_fmt.bits:
        raise ExportError("%s %s: %d entries need %d index bits, more than the %d bits of %s"
                          % (where, what, n, k, bound_fmt.bits, bound_fmt.text))
    return k


def _softmax(vals, L, X, where):
    """The softmax layer L on vals (input format X), bit for bit as the model format says."""
    np = _np()
    impl = L.get("implementation", "stable")
    if impl not in ("stable", "latency"):
        raise ExportError("%s implementation: %r is not stable or latency" % (where, impl))
    R = parse_fmt(L["quant"], where + " quant")
    E = parse_fmt(L.get("exp_table_quant", SOFTMAX_TYPE), where + " exp_table_quant")
    I = parse_fmt(L.get("inv_table_quant", SOFTMAX_TYPE), where + " inv_table_quant")
    A = parse_fmt(L.get("accum_quant", SOFTMAX_TYPE), where + " accum_quant")
    V = parse_fmt(L.get("inv_inp_quant", SOFTMAX_TYPE), where + " inv_inp_quant")
    s = 1 if X.signed else 0
    if impl == "stable":
        D = parse_fmt(L["inp_norm_quant"], where + " inp_norm_quant") \
            if "inp_norm_quant" in L else parse_fmt(
                "ap_ufixed<%d,%d>" % (X.bits - s, X.integer - s), where + " inp_norm_quant")
        P = D
    else:
        P = X
    size = L.get("table_size", 1024)
    n_e = _log2_size(L.get("exp_table_size", min(size, 1 << P.bits)), where, "exp_table_size",
                     P)
    n_v = _log2_size(L.get("inv_table_size", min(size, 1 << V.bits)), where, "inv_table_size",
                     V)
    scale = L.get("exp_scale", 1.0)
    s32 = np.float32(float(Fraction(str(scale))))  # decimal -> binary64 -> binary32
    if not math.isfinite(float(s32)) or s32 == 0:
        raise ExportError("%s exp_scale: %r is not finite and non-zero" % (where, scale))
    expf = _expf()
    sign = np.float32(-1.0 if impl == "stable" else 1.0)
    exp_a = []  # cast_A(exp_table[j]): the table entry as the sum's operand
    with np.errstate(over="ignore", divide="ignore"):
        for j in range(1 << n_e):
            x = np.float32(np.float32(float(_val_top(j, P, n_e))) * s32) * sign
            y = expf(float(x)) if expf is not None else float(np.exp(np.float32(x)))
            e = _f32_code(np.float32(y), E)
            exp_a.append(int(cast_codes(np.array([e], dtype=object), E.frac, A)[0]))
        inv = [_f32_code(np.float32(1.0) / np.float32(float(_val_top(j, V, n_v))), I)
               for j in range(1 << n_v)]
    # the inputs as codes of X
    sh = vals.S - X.frac
    cx = vals.V // (1 << sh) if sh >= 0 else vals.V * (1 << -sh)
    n, m = cx.shape
    out = np.empty((n, m), dtype=object)

    def reduce(es):
        if len(es) == 1:
            return es[0]
        if len(es) == 2:
            return _cast1(es[0] + es[1], A.frac, A)
        half = 1 << ((len(es) - 1).bit_length() - 1)  # the largest power of two below
        return _cast1(reduce(es[:half]) + reduce(es[half:]), A.frac, A)

    for r in range(n):
        row = [int(c) for c in cx[r].tolist()]
        if impl == "stable":
            mx = max(row)
            idx = [_top(_cast1(mx - c, X.frac, D), D, n_e) for c in row]
        else:
            idx = [_top(c, X, n_e) for c in row]
        es = [exp_a[k] for k in idx]
        v = _cast1(reduce(es), A.frac, V)
        rr = inv[_top(v, V, n_v)]
        for i, e in enumerate(es):
            out[r, i] = _cast1(e * rr, A.frac + I.frac, R)
    return Values(out, R.frac)


def _cast1(c, frac, f):
    """cast_f of the one value c / 2^frac: f's code."""
    np = _np()
    return int(cast_codes(np.array([c], dtype=object), frac, f)[0])


def evaluate(doc, rows, quantize_inputs=False):
    """The outputs (lists of Fractions) of the model document `doc` (parsed JSON) on the
    input vectors `rows` (numbers or Fractions): exact arithmetic of the model format.

    The inputs must be exact in input.quant (a 0-bit element: 0) unless quantize_inputs,
    which rounds them as `mlp2rtl sim --quantize-inputs` does (rnd_conv, sat)."""
    np = _np()
    n_in = int(doc["input"]["size"])
    q_in = parse_quant(doc["input"]["quant"], "input.quant", n_in)
    fmts = q_in if isinstance(q_in, list) else [q_in] * n_in
    cols, fracs = [], []
    for e, f in enumerate(fmts):
        col = []
        for r, row in enumerate(rows):
            v = Fraction(row[e]) if not isinstance(row[e], Fraction) else row[e]
            if f.bits == 0:
                if v != 0 and not quantize_inputs:
                    raise ExportError("input %d, element %d: %s, but the element is constant "
                                      "zero (a 0-bit format)" % (r, e, v))
                col.append(0)
                continue
            s = v * (Fraction(2) ** f.frac)
            if quantize_inputs:
                c = max(min(round(s), f.max_code), f.min_code)
            else:
                if s.denominator != 1 or not f.min_code <= s <= f.max_code:
                    raise ExportError("input %d, element %d: %s is not exact in %s"
                                      % (r, e, v, f.text))
                c = int(s)
            col.append(c)
        cols.append(np.array(col, dtype=object))
        fracs.append(f.frac if f.bits > 0 else 0)
    vals = Values.from_columns(cols, fracs)
    cur = fmts  # the format of each element of the vector, as the layers go
    for li, L in enumerate(doc["layers"]):
        where = "layer %d %r" % (li, L.get("name"))
        kind = L["type"]
        m = vals.V.shape[1]
        if kind == "dense":
            units = int(L["units"])
            acc = L.get("accum_quant", "auto")
            A = _auto_accum(L, cur, where) if acc in (None, "auto") else \
                parse_fmt(acc, where + " accum_quant")
            vals = _dense(vals, L, where)
            cur = _elements(parse_quant(L["result_quant"], where + " result_quant", units)
                            if "result_quant" in L else A, units)
            continue
        if kind == "argmax":
            vals = _argmax(vals)
            b = max((m - 1).bit_length(), 1)
            cur = [parse_fmt("UQ%d.%d" % (b, b), where)]
            continue
        if kind == "softmax":
            vals = _softmax(vals, L, _one_format(cur, where), where)
            cur = [parse_fmt(L["quant"], where + " quant")] * m
            continue
        q = parse_quant(L["quant"], where + " quant", m) if "quant" in L else None
        if q is not None:
            cur = _elements(q, m)
        if kind == "relu":
            vals = Values(np.where(vals.V > 0, vals.V, 0).astype(object), vals.S)
        elif kind == "hard_tanh":
            vals = _unify(vals, max(vals.S, 0))
            one = 1 << vals.S
            vals = Values(np.minimum(np.maximum(vals.V, -one), one).astype(object), vals.S)
        elif kind in ("tanh", "sigmoid"):
            vals = _tanh_sigmoid(vals, L, where)
            continue
        elif kind not in ("linear", "quantize"):
            raise ExportError("%s: unknown layer type %r" % (where, kind))
        if q is not None:
            vals = cast(vals, q)
    return vals.fractions()
