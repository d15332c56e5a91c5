#!/usr/bin/env python3
"""Where hls4ml 1.3.0's tanh/sigmoid tables equal the spec's, entry by entry.

    table_agreement.py [--max-frac 24] [--examples]

hls4ml builds its tables in single precision (nnet_activation.h):

    tanh:    float in_val = 2 * 4.0 * (ii - float(N) / 2.0) / float(N);
             table_t real_val = tanh(in_val);                        // tanhf
    sigmoid: float in_val = 2 * 8.0 * (ii - float(N) / 2.0) / float(N);
             real_val = (float)(1.0 / (float)(1 + expf(-in_val)));

then casts the float to table_t with table_t's rounding mode. The spec casts
the real tanh / sigma of the same points. This script redoes both: the float
path with the C library's tanhf/expf through ctypes (the same glibc functions
hls4ml's g++ build calls; checked against hls4ml's own C simulation on all
65536 entries of six table formats), the real path with 60-digit decimals.
For every table size N = 2 .. 65536 and every rounding mode it prints the
largest number of fractional bits F of the table format such that every table
with at most F fractional bits agrees ("-" = no disagreement up to
--max-frac). The overflow mode does not matter (it acts on the rounded code,
which is then the same). With --examples, the first disagreeing entry of each
row is shown. Standard library only; needs a C library with tanhf and expf.
"""

import argparse
import ctypes
import ctypes.util
from decimal import Decimal, getcontext

MODES = ["trn", "trn_zero", "rnd", "rnd_zero", "rnd_inf", "rnd_min_inf", "rnd_conv"]
NMAX = 65536
SCALE = 90  # values are held as integers times 2^-SCALE (every float32 here is exact)


def libm():
    lib = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")
    for f in ("tanhf", "expf"):
        getattr(lib, f).restype = ctypes.c_float
        getattr(lib, f).argtypes = [ctypes.c_float]
    return lib


def f32(v):
    return ctypes.c_float(v).value


def scaled_float(v):
    """A float (exactly) as an integer times 2^-SCALE."""
    m, e = float(v).as_integer_ratio()
    assert (1 << SCALE) % e == 0, v
    return m * ((1 << SCALE) // e)


def scaled_real(d):
    """A 60-digit decimal as floor(d * 2^SCALE); the reals here are irrational
    (tanh, sigma of non-zero dyadic points), never within 2^-SCALE of a grid point
    that matters, so the floor decides every rounding exactly."""
    return int((d * (Decimal(2) ** SCALE)).to_integral_value(rounding="ROUND_FLOOR"))


def entries(fn, lib, n=NMAX):
    """The real and the float32 entries of an n-entry table (scaled integers)."""
    getcontext().prec = 60
    R = 4 if fn == "tanh" else 8
    real, flt = [], []
    for k in range(n):
        num = 2 * R * (k - n // 2)
        x = Decimal(num) / Decimal(n)
        xf = f32(num / n)  # exact: a dyadic with few bits
        if fn == "tanh":
            if num == 0:
                r = Decimal(0)
            else:
                e = (2 * x).exp()
                r = (e - 1) / (e + 1)
            fv = lib.tanhf(xf)
        else:
            r = 1 / (1 + (-x).exp())
            fv = f32(1.0 / f32(1 + lib.expf(-xf)))
        # tanh(0) = 0 and sigma(0) = 1/2 are the only dyadic reals here: exact
        sr = scaled_real(r)
        real.append((sr, Decimal(sr) == r * (Decimal(2) ** SCALE)))
        flt.append(scaled_float(fv))
    return real, flt


def round_code(v, exact, f, mode):
    """Round a value to f fractional bits (the integer code before overflow).
    exact: the value is v * 2^-SCALE; else it lies strictly between v and v + 1
    (times 2^-SCALE), so it is never on a grid point nor a half point."""
    sh = SCALE - f
    q, r = divmod(v, 1 << sh)
    half = 1 << (sh - 1)
    neg = v < 0
    if mode == "trn":
        return q
    if mode == "trn_zero":
        return q + 1 if neg and (r or not exact) else q
    if not exact:
        return q + (1 if r >= half else 0)
    if r != half:
        return q + (1 if r > half else 0)
    return q + {"rnd": 1, "rnd_zero": 1 if neg else 0, "rnd_inf": 0 if neg else 1,
                "rnd_min_inf": 0, "rnd_conv": q & 1}[mode]


def differences(fn, n, frac, mode):
    """The entries of an n-entry hls4ml table with `frac` fractional bits and
    rounding `mode` that differ from the spec's: [(k, x, spec code, hls4ml code)]
    (codes before overflow)."""
    real, flt = entries(fn, libm(), n)
    R = 4 if fn == "tanh" else 8
    out = []
    for k in range(n):
        a = round_code(real[k][0], real[k][1], frac, mode)
        b = round_code(flt[k], True, frac, mode)
        if a != b:
            out.append((k, Decimal(2 * R * (k - n // 2)) / Decimal(n), a, b))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--max-frac", type=int, default=24)
    ap.add_argument("--examples", action="store_true")
    args = ap.parse_args()
    lib = libm()
    for fn in ("tanh", "sigmoid"):
        real, flt = entries(fn, lib)
        R = 4 if fn == "tanh" else 8
        # first[mode][k] = the smallest f at which entry k (of the 65536 grid) differs
        first = {m: [None] * NMAX for m in MODES}
        for k in range(NMAX):
            (rv, ex), fv = real[k], flt[k]
            for m in MODES:
                for f in range(0, args.max_frac + 1):
                    if round_code(rv, ex, f, m) != round_code(fv, True, f, m):
                        first[m][k] = f
                        break
        print("%s (range %d): largest table fractional bits with every entry equal to the spec's"
              % (fn, R))
        print("  %6s  %s" % ("N", "  ".join("%11s" % m for m in MODES)))
        examples = []
        for lg in range(1, 17):
            N = 1 << lg
            step = NMAX // N
            row = []
            for m in MODES:
                fs = [(first[m][j * step], j) for j in range(N) if first[m][j * step] is not None]
                if not fs:
                    row.append("-")
                    continue
                f, j = min(fs)
                row.append(str(f - 1))
                if args.examples and m in ("trn", "rnd_conv"):
                    k = j * step
                    x = Decimal(2 * R * (j - N // 2)) / Decimal(N)
                    examples.append(
                        "  N=%d %s: entry %d, x=%s: real %.20f, float32 %.20f -> at %d fractional "
                        "bits the spec gives code %d, hls4ml %d"
                        % (N, m, j, x, Decimal(real[k][0]) / (Decimal(2) ** SCALE),
                           Decimal(flt[k]) / (Decimal(2) ** SCALE), f,
                           round_code(real[k][0], real[k][1], f, m), round_code(flt[k], True, f, m)))
            print("  %6d  %s" % (N, "  ".join("%11s" % v for v in row)))
        for e in examples:
            print(e)
        print()


if __name__ == "__main__":
    main()
