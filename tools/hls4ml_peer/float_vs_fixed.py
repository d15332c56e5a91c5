#!/usr/bin/env python3
"""Error of a quantized model against its float network.

    float_vs_fixed.py FLOAT_WEIGHTS.json MODEL.json VECTORS.csv QUANT_OUT.csv [--subset NAME:FIRST:COUNT ...]

FLOAT_WEIGHTS.json is an upstream dump (models/upstream/*/float-weights.json:
layers[k].kernel in Keras layout, bias, activation). VECTORS.csv holds the raw
input codes, QUANT_OUT.csv the raw output codes of the quantized model for them
(`mlp2rtl sim MODEL --input VECTORS.csv --raw`). The float network is evaluated
in float64 on the exact real values of the inputs (the same numbers the
quantized model saw), and for each output the largest absolute error and the
RMS error of the quantized output are printed, over all vectors and over each
--subset (vectors FIRST .. FIRST+COUNT-1). Uses numpy when it is there (the peer
venv has it), else the standard library (math.fsum), which is slower.
"""

import argparse
import json
import math
import sys

sys.path.insert(0, __import__("os").path.dirname(__file__))
import peer  # noqa: E402  (format parsing, vectors)

ACT = {"tanh": math.tanh, "linear": lambda v: v, "relu": lambda v: max(0.0, v),
       "sigmoid": lambda v: 1.0 / (1.0 + math.exp(-v))}


def float_net(layers, x):
    """The float network in float64 (exactly summed: math.fsum)."""
    for L in layers:
        f = ACT[L["activation"]]
        k, b = L["kernel"], L["bias"]
        x = [f(math.fsum([x[i] * k[i][j] for i in range(len(x))] + [b[j]])) for j in range(len(b))]
    return x


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("float_weights")
    ap.add_argument("model")
    ap.add_argument("vectors")
    ap.add_argument("quant_out")
    ap.add_argument("--subset", action="append", default=[], help="NAME:FIRST:COUNT")
    args = ap.parse_args()

    net = json.load(open(args.float_weights))
    doc, in_fmt, n_in, layers = peer.load_model(args.model)
    out_fmt = layers[-1].out_fmt
    n_out = len(net["layers"][-1]["bias"])
    names = (doc.get("output") or {}).get("names") or ["y%d" % j for j in range(n_out)]
    xs = peer.read_codes(args.vectors, n_in, args.vectors)
    qs = peer.read_codes(args.quant_out, n_out, args.quant_out)
    if len(xs) != len(qs):
        sys.exit("float_vs_fixed.py: %d vectors but %d outputs" % (len(xs), len(qs)))
    try:
        import numpy as np
    except ImportError:
        np = None
    if np is not None:  # the same float64 network, a layer at a time for all vectors
        x = np.ldexp(np.array(xs, dtype=np.float64), -in_fmt.frac)
        for L in net["layers"]:
            x = x @ np.array(L["kernel"], dtype=np.float64) + np.array(L["bias"], dtype=np.float64)
            x = {"tanh": np.tanh, "linear": lambda v: v, "relu": lambda v: np.maximum(v, 0.0),
                 "sigmoid": lambda v: 1.0 / (1.0 + np.exp(-v))}[L["activation"]](x)
        q = np.ldexp(np.array(qs, dtype=np.float64), -out_fmt.frac)
        err = (q - x).tolist()
        flt = x.tolist()
    else:
        err, flt = [], []
        for xc, qc in zip(xs, qs):
            x = [float(in_fmt.value(c)) for c in xc]
            y = float_net(net["layers"], x)
            flt.append(y)
            err.append([float(out_fmt.value(c)) - y[j] for j, c in enumerate(qc)])

    subsets = [("all", 0, len(err))]
    for s in args.subset:
        name, first, count = s.split(":")
        subsets.append((name, int(first), int(count)))
    lsb = 2.0 ** -out_fmt.frac
    lo, hi = float(out_fmt.value(out_fmt.min_code)), float(out_fmt.value(out_fmt.max_code))
    print("float-vs-fixed %s (output %s: range [%g, %g], LSB %g):"
          % (doc.get("name"), out_fmt.q(), lo, hi, lsb))
    print("  %-8s %-20s %6s %11s %11s %9s %9s | %13s %11s %11s %9s"
          % ("vectors", "output", "count", "max |err|", "RMS err", "max LSB", "RMS LSB",
             "float in range", "max |err|", "RMS err", "RMS LSB"))
    for name, first, count in subsets:
        part = err[first:first + count]
        fpart = flt[first:first + count]
        for j in range(n_out):
            e = [r[j] for r in part]
            ein = [r[j] for r, f in zip(part, fpart) if lo <= f[j] <= hi]
            mx, rms = stats(e)
            mxi, rmsi = stats(ein)
            print("  %-8s %-20s %6d %11.4g %11.4g %9.1f %9.1f | %6d (%4.1f%%) %11.4g %11.4g %9.2f"
                  % (name, names[j], len(e), mx, rms, mx / lsb, rms / lsb,
                     len(ein), 100.0 * len(ein) / len(e), mxi, rmsi, rmsi / lsb))
    print("  (float in range: the vectors whose float output lies inside the output format's range;"
          " outside it the quantized output saturates or wraps as its format says)")


def stats(e):
    if not e:
        return float("nan"), float("nan")
    return max(abs(v) for v in e), math.sqrt(math.fsum(v * v for v in e) / len(e))


if __name__ == "__main__":
    main()
