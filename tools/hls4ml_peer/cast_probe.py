#!/usr/bin/env python3
"""Every cast of the spec against the ap_fixed headers hls4ml ships.

    cast_probe.py --mlp2rtl BIN [--pairs N] [--seed S] [--keep DIR]

hls4ml's arithmetic is ap_fixed assignment (`cast_F` in the spec: round with
F's rounding mode, then fit with F's overflow mode). This draws N seeded
(source, destination) format pairs, biased toward the awkward ones (1-bit
formats, negative integer bits, more integer bits than bits, unsigned/signed
mixes, source bits entirely below or above the destination's), with every
rounding x overflow mode, and casts every code of the source format:

  * with ap_fixed (hls4ml's templates/vivado/ap_types, compiled once with g++;
    each pair runs in its own process, so an ap_fixed assertion is caught);
  * with `mlp2rtl sim --raw` on the model  input = source, one `linear`
    layer with quant = destination.

It prints a summary and each disagreement (pair, source code, both results);
an aborted ap_fixed cast is listed separately (hls4ml cannot express that
cast; mlp2rtl's result is shown). The one known kind of abort: a rounding mode
other than TRN when every source bit lies below the destination's LSB
(ap_fixed reads the rounding bit above the source's MSB and asserts). Exit
status 1 on a disagreement or on any other abort. Runs with any python3 (standard library) and g++; it finds the
ap_types headers in the peer venv (setup.sh) or via --ap-types.
"""

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile

ROUND = ["TRN", "TRN_ZERO", "RND", "RND_ZERO", "RND_INF", "RND_MIN_INF", "RND_CONV"]
OVF = ["WRAP", "SAT", "SAT_ZERO", "SAT_SYM"]


def fmt_ap(bits, integer, signed, r=None, o=None):
    kind = "ap_fixed" if signed else "ap_ufixed"
    if r is None:
        return "%s<%d,%d>" % (kind, bits, integer)
    return "%s<%d,%d,AP_%s,AP_%s>" % (kind, bits, integer, r, o)


def codes(bits, signed):
    return range(-(1 << (bits - 1)), 1 << (bits - 1)) if signed else range(0, 1 << bits)


def draw_pairs(n, seed):
    rng = random.Random(seed)
    pairs = []
    while len(pairs) < n:
        sb = rng.choice([1, 2, 3, 4, 5, 6, 8])
        ss = rng.random() < 0.75
        si = rng.randint(-4, sb + 4)
        db = rng.choice([1, 2, 3, 4, 5, 6, 8])
        ds = rng.random() < 0.75
        kind = rng.random()
        sf = sb - si
        if kind < 0.2:      # every source bit below the destination's LSB
            df = rng.randint(sf - sb - 3, sf - sb)
        elif kind < 0.4:    # every source bit above the destination's MSB
            df = rng.randint(sf + db, sf + db + 3)
        else:
            df = rng.randint(sf - 4, sf + 4)
        di = db - df
        r, o = rng.choice(ROUND), rng.choice(OVF)
        if o == "SAT_SYM" and ds and db < 2:
            continue
        if not ss and sb < 1 or not ds and db < 1:
            continue
        pairs.append(((sb, si, ss), (db, di, ds, r, o)))
    return pairs


def find_ap_types(explicit):
    if explicit:
        return explicit
    venv = os.environ.get("MLP2RTL_PEER_VENV", os.path.expanduser("~/.cache/mlp2rtl/hls4ml-venv"))
    for root, dirs, files in os.walk(os.path.join(venv, "lib")):
        if root.endswith(os.path.join("hls4ml", "templates", "vivado", "ap_types")):
            return root
    sys.exit("cast_probe.py: no ap_types headers found; run setup.sh or pass --ap-types")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mlp2rtl", required=True)
    ap.add_argument("--pairs", type=int, default=400)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--ap-types")
    ap.add_argument("--keep", help="keep the work files here")
    args = ap.parse_args()
    inc = find_ap_types(args.ap_types)
    work = args.keep or tempfile.mkdtemp(prefix="mlp2rtl-cast-probe-")
    os.makedirs(work, exist_ok=True)
    pairs = draw_pairs(args.pairs, args.seed)

    src = ["#include <ap_fixed.h>", "#include <cstdio>", "#include <cstdlib>",
           "template <class D, class S> void run(long lo, long hi) {",
           "  for (long c = lo; c <= hi; c++) { S s; s.V = c; D d = s;",
           "    printf(\"%lld\\n\", (long long)d.V.to_int64()); }",
           "}", "int main(int argc, char** argv) {", "  switch (atoi(argv[1])) {"]
    for k, ((sb, si, ss), (db, di, ds, r, o)) in enumerate(pairs):
        cs = codes(sb, ss)
        src.append("  case %d: run<%s, %s>(%dL, %dL); break;"
                   % (k, fmt_ap(db, di, ds, r, o), fmt_ap(sb, si, ss), cs[0], cs[-1]))
    src += ["  }", "  return 0;", "}"]
    cpp = os.path.join(work, "casts.cpp")
    exe = os.path.join(work, "casts")
    with open(cpp, "w") as f:
        f.write("\n".join(src) + "\n")
    r = subprocess.run(["g++", "-O1", "-w", "-I", inc, cpp, "-o", exe], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("cast_probe.py: g++ failed:\n" + r.stderr[-4000:])

    vec = os.path.join(work, "v.csv")
    aborts, wrong, checked = [], [], 0
    for k, ((sb, si, ss), (db, di, ds, rm, om)) in enumerate(pairs):
        cs = list(codes(sb, ss))
        model = {"format": "mlp2rtl.model/1", "name": "cast%d" % k,
                 "input": {"size": 1, "quant": fmt_ap(sb, si, ss)},
                 "layers": [{"type": "linear", "name": "c", "quant": fmt_ap(db, di, ds, rm, om)}]}
        mpath = os.path.join(work, "m.json")
        with open(mpath, "w") as f:
            json.dump(model, f)
        with open(vec, "w") as f:
            f.write("".join("%d\n" % c for c in cs))
        m = subprocess.run([args.mlp2rtl, "sim", mpath, "--input", vec, "--raw"],
                           capture_output=True, text=True)
        if m.returncode != 0:
            sys.exit("cast_probe.py: mlp2rtl refused %s -> %s: %s"
                     % (fmt_ap(sb, si, ss), fmt_ap(db, di, ds, rm, om), m.stderr.strip()))
        want = [int(v) for v in m.stdout.split()]
        h = subprocess.run([exe, str(k)], capture_output=True, text=True)
        got = [int(v) for v in h.stdout.split()]
        pair = "%s -> %s" % (fmt_ap(sb, si, ss), fmt_ap(db, di, ds, rm, om))
        if h.returncode != 0:
            c = cs[len(got)]
            # the known case: a rounding mode that looks at the bit below the
            # destination's LSB, when that bit lies above the source's MSB
            known = rm != "TRN" and (db - di) <= -si
            (aborts if known else wrong).append("%s: ap_fixed aborts at source code %d (%s); mlp2rtl gives %d"
                          % (pair, c, (h.stderr.strip().splitlines() or ["?"])[-1][-90:], want[len(got)]))
            continue
        checked += 1
        for c, a, b in zip(cs, want, got):
            if a != b:
                wrong.append("%s: source code %d: mlp2rtl %d, ap_fixed %d" % (pair, c, a, b))
                break
    print("cast_probe: %d pairs, %d compared exhaustively, %d disagree, %d abort in ap_fixed"
          % (len(pairs), checked, len(wrong), len(aborts)))
    for w in wrong:
        print("  DIFFERS  " + w)
    for a in aborts:
        print("  ABORTS   " + a)
    return 1 if wrong else 0


if __name__ == "__main__":
    sys.exit(main())
