#!/usr/bin/env python3
"""Run an mlp2rtl model (model.json v1) through hls4ml's bit-accurate C simulation.

    peer.py MODEL.json VECTORS.csv OUT.csv [options]

VECTORS.csv holds raw input codes (one vector per line, as `mlp2rtl sim --raw`
reads them); OUT.csv receives the raw output codes of the model's output format
(as `mlp2rtl sim --raw` writes them).

What it does:
  1. runs `mlp2rtl export-hls4ml MODEL` (--mlp2rtl BIN): the Keras model
     (Input, one Dense per dense layer, one Activation per activation layer)
     with the model's exact weights, and the hls4ml config (io_parallel,
     Latency strategy, Vitis backend by default) with every type given per
     layer: input result_t; dense weight_t, bias_t, accum_t, result_t;
     activation result_t, table_t, table_size;
  2. builds and converts it with hls4ml_project.py (the export's
     build_hls4ml.py), then checks every type hls4ml ended up with against
     the types this script derives from the model on its own (its own
     computation of the spec's exact `auto` accumulator, table defaults and
     hls4ml's layer names);
  3. compiles it with hls4ml (g++), feeds the inputs converted exactly to
     real values (float64), and converts the outputs back to raw codes
     (refusing any value that is not exactly on the output grid).

With --reference REF.csv (the raw outputs of `mlp2rtl sim --raw`) it also
compares, prints the number of mismatching vectors, and for the first one
shows every layer's values from hls4ml (hls4ml's trace) next to mlp2rtl's
(prefix models run with --mlp2rtl BIN) and names the first layer that differs.
The exit status is then 1 on any mismatch (2 on an error).

Before compiling it warns when the model lies outside the domain where hls4ml
and the spec agree (a table whose float32 entries differ from the exact ones,
a coarse table index; docs/hls4ml.md) and refuses what hls4ml cannot run:
exact tanh/sigmoid, other table ranges, hard_tanh, casts that abort ap_fixed.

Needs the venv made by setup.sh (hls4ml 1.3.0, keras 3, jax); run as
    $(tools/hls4ml_peer/setup.sh) tools/hls4ml_peer/peer.py ...
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from fractions import Fraction

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
# the Keras model and hls4ml config come from `mlp2rtl export-hls4ml`; building and
# converting them, and the code/value conversions, are shared with its build_hls4ml.py
from hls4ml_project import (  # noqa: E402  (sets KERAS_BACKEND=jax etc. before Keras loads)
    ProjectError, ap_of_precision, check_types as check_expected, convert, read_codes,
    to_codes, to_values,
)

ROUNDING = {
    "trn": "AP_TRN", "trn_zero": "AP_TRN_ZERO", "rnd": "AP_RND", "rnd_zero": "AP_RND_ZERO",
    "rnd_inf": "AP_RND_INF", "rnd_min_inf": "AP_RND_MIN_INF", "rnd_conv": "AP_RND_CONV",
}
OVERFLOW = {"wrap": "AP_WRAP", "sat": "AP_SAT", "sat_zero": "AP_SAT_ZERO", "sat_sym": "AP_SAT_SYM"}

# The ranges hls4ml 1.3.0's nnet::tanh / nnet::sigmoid tables are built for.
HLS4ML_TABLE_RANGE = {"tanh": Fraction(4), "sigmoid": Fraction(8)}
# hls4ml 1.3.0's default for the softmax table, sum and inverse-input types
HLS4ML_SOFTMAX_TYPE = "ap_fixed<18,8,AP_RND,AP_SAT>"
HLS4ML_DEFAULT_TABLE = {"size": 1024, "quant": "Q18.8"}


class PeerError(Exception):
    pass


WARNINGS = []  # ways the model leaves the domain where hls4ml and the spec agree


def warn(msg):
    WARNINGS.append(msg)
    print("peer.py: warning: " + msg, file=sys.stderr)


# --------------------------------------------------------------------------
# fixed-point formats (the spellings of the spec)
# --------------------------------------------------------------------------

class Fmt:
    def __init__(self, bits, integer, signed=True, rounding="trn", overflow="wrap"):
        self.bits, self.integer, self.signed = int(bits), int(integer), bool(signed)
        self.rounding, self.overflow = rounding, overflow

    @property
    def frac(self):
        return self.bits - self.integer

    @property
    def min_code(self):
        return -(1 << (self.bits - 1)) if self.signed else 0

    @property
    def max_code(self):
        return (1 << (self.bits - 1)) - 1 if self.signed else (1 << self.bits) - 1

    def value(self, code):
        return Fraction(code) / (Fraction(2) ** self.frac)

    def code_of(self, value, where):
        """The raw code of an exact value on this format's grid (else an error)."""
        c = Fraction(value) * (Fraction(2) ** self.frac)
        if c.denominator != 1 or not self.min_code <= c.numerator <= self.max_code:
            raise PeerError("%s: %s is not a value of %s" % (where, value, self.ap()))
        return c.numerator

    def ap(self, modes=True):
        """The ap_fixed spelling hls4ml parses (always with explicit modes)."""
        kind = "ap_fixed" if self.signed else "ap_ufixed"
        if not modes:
            return "%s<%d,%d>" % (kind, self.bits, self.integer)
        return "%s<%d,%d,%s,%s>" % (kind, self.bits, self.integer,
                                    ROUNDING[self.rounding], OVERFLOW[self.overflow])

    @property
    def text(self):
        return self.ap()

    def q(self):
        """The QM.N spelling (UQM.N unsigned), without modes."""
        return "%sQ%d.%d" % ("" if self.signed else "U", self.bits, self.integer)

    def plain(self):
        """The same width with trn/wrap (modes of weights/inputs have no effect)."""
        return Fmt(self.bits, self.integer, self.signed)

    def __repr__(self):
        return self.ap()


_Q_RE = re.compile(r"^(U?)Q(\d+)\.(-?\d+)$")
_AP_RE = re.compile(r"^(ap_fixed|ap_ufixed|fixed|ufixed)\s*<\s*(\d+)\s*,\s*(-?\d+)\s*((?:,\s*[A-Za-z_0-9]+\s*)*)>$")


def _mode(word, table, what):
    w = word.strip().lower()
    if w.startswith("ap_"):
        w = w[3:]
    if w not in table:
        raise PeerError("unknown %s mode %r" % (what, word))
    return w


def parse_fmt(spec, where):
    if isinstance(spec, dict):
        return Fmt(spec["bits"], spec["integer"], spec.get("signed", True),
                   spec.get("rounding", "trn"), spec.get("overflow", "wrap"))
    if not isinstance(spec, str):
        raise PeerError("%s: cannot read format %r" % (where, spec))
    s = spec.strip()
    m = _Q_RE.match(s)
    if m:
        return Fmt(int(m.group(2)), int(m.group(3)), m.group(1) != "U")
    m = _AP_RE.match(s)
    if not m:
        raise PeerError("%s: cannot read format %r" % (where, spec))
    extra = [p for p in m.group(4).split(",") if p.strip()]
    rounding = _mode(extra[0], ROUNDING, "rounding") if len(extra) > 0 else "trn"
    overflow = _mode(extra[1], OVERFLOW, "overflow") if len(extra) > 1 else "wrap"
    return Fmt(int(m.group(2)), int(m.group(3)), "ufixed" not in m.group(1), rounding, overflow)


# --------------------------------------------------------------------------
# the model file
# --------------------------------------------------------------------------

def exact(v, where):
    """A JSON number (parsed as its decimal text) as an exact fraction."""
    if isinstance(v, Fraction):
        return v
    if not isinstance(v, Num):
        raise PeerError("%s: not a number: %r" % (where, v))
    return Fraction(str(v))


class Layer:
    pass


def decimal_text(q):
    """The exact decimal expansion of a dyadic fraction."""
    q = Fraction(q)
    sign = "-" if q < 0 else ""
    q = abs(q)
    n = 0
    while q.denominator != 1 and n < 200:
        q *= 10
        n += 1
    digits = str(q.numerator).rjust(n + 1, "0")
    return sign + (digits[:-n] + "." + digits[-n:] if n else digits + ".0")


class Num(str):
    """A JSON number kept as its decimal text (written back unquoted)."""


def dump_json(obj):
    """JSON text in which every number is written back exactly as it was read."""
    if isinstance(obj, Num):
        return str(obj)
    if isinstance(obj, str):
        return json.dumps(obj)
    if isinstance(obj, bool) or obj is None:
        return json.dumps(obj)
    if isinstance(obj, (int, float)):
        return repr(obj)
    if isinstance(obj, dict):
        return "{" + ", ".join("%s: %s" % (json.dumps(k), dump_json(v)) for k, v in obj.items()) + "}"
    return "[" + ", ".join(dump_json(v) for v in obj) + "]"


def read_json(path):
    with open(path) as f:
        return json.load(f, parse_float=Num, parse_int=Num)


def load_model(path):
    doc = read_json(path)
    if doc.get("format") != "mlp2rtl.model/1":
        raise PeerError("%s: not an mlp2rtl.model/1 file" % path)
    in_fmt = parse_fmt(doc["input"]["quant"], "input.quant")
    n_in = int(doc["input"]["size"])
    layers = []
    cur_fmt, width = in_fmt, n_in
    for li, d in enumerate(doc["layers"]):
        L = Layer()
        L.type, L.name = d["type"], d["name"]
        L.in_fmt, L.n_in = cur_fmt, width
        L.table = None
        where = "layer %d (%s)" % (li, L.name)
        if L.type == "dense":
            L.units = int(d["units"])
            L.w_fmt = parse_fmt(d["weight_quant"], where + " weight_quant")
            if "kernel_raw" in d:
                L.kernel = [[L.w_fmt.value(int(c)) for c in row] for row in d["kernel_raw"]]
            else:
                L.kernel = [[exact(v, where) for v in row] for row in d["kernel"]]
            use_bias = d.get("use_bias", True) and ("bias" in d or "bias_raw" in d)
            L.b_fmt = parse_fmt(d["bias_quant"], where + " bias_quant") if use_bias else None
            if not use_bias:
                L.bias = None
            elif "bias_raw" in d:
                L.bias = [L.b_fmt.value(int(c)) for c in d["bias_raw"]]
            else:
                L.bias = [exact(v, where) for v in d["bias"]]
            for i, row in enumerate(L.kernel):
                for j, v in enumerate(row):
                    L.w_fmt.code_of(v, "%s kernel[%d][%d]" % (where, i, j))
            for j, v in enumerate(L.bias or []):
                L.b_fmt.code_of(v, "%s bias[%d]" % (where, j))
            acc = d.get("accum_quant", "auto")
            L.acc_auto = acc == "auto"
            L.acc_fmt = auto_accumulator(L) if L.acc_auto else parse_fmt(acc, where + " accum_quant")
            rq = d.get("result_quant")
            L.out_fmt = parse_fmt(rq, where + " result_quant") if rq is not None else L.acc_fmt
            width = L.units
        elif L.type in ("tanh", "sigmoid", "relu", "linear", "quantize", "hard_tanh"):
            q = d.get("quant")
            if q is None and L.type in ("tanh", "sigmoid", "hard_tanh"):
                raise PeerError("%s: quant is required" % where)
            L.out_fmt = parse_fmt(q, where + " quant") if q is not None else cur_fmt
            L.table = None
            if L.type in ("tanh", "sigmoid"):
                t = d.get("table")
                if t is None:
                    raise PeerError("%s: exact %s (no table) has no hls4ml counterpart; "
                                    "give \"table\"" % (where, L.type))
                if t == "hls4ml":
                    t = {}
                t = dict(t)
                size = int(t.get("size", HLS4ML_DEFAULT_TABLE["size"]))
                rng = exact(t.get("range", HLS4ML_TABLE_RANGE[L.type]), where + " table.range")
                tq = parse_fmt(t.get("quant", HLS4ML_DEFAULT_TABLE["quant"]), where + " table.quant")
                if rng != HLS4ML_TABLE_RANGE[L.type]:
                    raise PeerError("%s: table range %s: hls4ml's %s table has range %s only"
                                    % (where, rng, L.type, HLS4ML_TABLE_RANGE[L.type]))
                if L.in_fmt.frac < 0 and size < 2 * rng:
                    # nnet::tanh computes data * N / 8 in ap_fixed: the quotient keeps the
                    # input's fractional bits (here negative), so it is truncated toward
                    # zero to a multiple of 2^-frac before the int conversion
                    warn("%s: input %s has %d fractional bits and the table has %d < %s "
                         "entries: hls4ml truncates x*N/(2R) to a multiple of %d before "
                         "indexing, the spec does not"
                         % (where, L.in_fmt.q(), L.in_fmt.frac, size, 2 * rng,
                            2 ** -L.in_fmt.frac))
                diff = table_differences(L.type, size, tq)
                if diff:
                    k, x, a, b = diff[0]
                    warn("%s: hls4ml's %d-entry %s table in %s differs from the spec's in %d "
                         "entries (it computes them in float32), e.g. entry %d (x = %s): spec "
                         "code %d, hls4ml code %d"
                         % (where, size, L.type, tq.ap(), len(diff), k, x, a, b))
                L.table = (size, rng, tq)
        elif L.type == "softmax":
            # hls4ml's softmax config: its defaults, the types the model file gives
            q = d.get("quant")
            if q is None:
                raise PeerError("%s: quant is required" % where)
            L.out_fmt = parse_fmt(q, where + " quant")
            L.softmax = {}
            for key, hkey in (("exp_table_quant", "exp_table_t"), ("inv_table_quant", "inv_table_t"),
                              ("accum_quant", "accum_t"), ("inv_inp_quant", "inv_inp_t")):
                L.softmax[hkey] = parse_fmt(d.get(key, HLS4ML_SOFTMAX_TYPE), where + " " + key)
            impl = d.get("implementation", "stable")
            if impl not in ("stable", "latency"):
                raise PeerError("%s: softmax implementation %r" % (where, impl))
            L.softmax_impl = impl
            # the one table_size hls4ml has, lowered to 2^min(input width, inverse table width)
            size = int(d.get("table_size", 1024))
            size = min(size, 2 ** min(L.in_fmt.bits, L.softmax["inv_table_t"].bits))
            for key in ("exp_table_size", "inv_table_size", "inp_norm_quant", "exp_scale"):
                if key in d:
                    raise PeerError("%s: softmax field %s has no hls4ml config counterpart" % (where, key))
            L.softmax_size = size
        else:
            raise PeerError("%s: layer type %r is not supported by the peer" % (where, L.type))
        if L.type == "hard_tanh":
            # hls4ml 1.3.0's Keras 3 front end turns Activation('hard_tanh') into a
            # plain Activation whose C++ config lacks slope/shift: g++ fails.
            raise PeerError("%s: hard_tanh has no working hls4ml 1.3.0 Keras 3 counterpart" % where)
        if L.name.lower() == INPUT_NAME:
            raise PeerError("%s: the name %s is the peer's own input layer" % (where, INPUT_NAME))
        cur_fmt = L.out_fmt
        layers.append(L)
    return doc, in_fmt, n_in, layers


def table_differences(fn, size, tq):
    """The entries where hls4ml's float32 table differs from the spec's
    (table_agreement.py); [] when the C library's tanhf/expf cannot be loaded."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import table_agreement
    try:
        return table_agreement.differences(fn, size, tq.frac, tq.rounding)
    except OSError:
        return []


def auto_accumulator(L):
    """The spec's exact accumulator: F = max(frac x + frac w, frac b); the fewest
    integer bits holding every value any unit can reach (from the actual weights
    and the input format's range), at least one bit in all."""
    F = L.in_fmt.frac + L.w_fmt.frac
    if L.bias is not None:
        F = max(F, L.b_fmt.frac)
    xlo, xhi = L.in_fmt.value(L.in_fmt.min_code), L.in_fmt.value(L.in_fmt.max_code)
    scale = Fraction(2) ** F
    lo_all, hi_all = 0, 0
    for j in range(L.units):
        lo = hi = L.bias[j] if L.bias is not None else Fraction(0)
        for i in range(L.n_in):
            w = L.kernel[i][j]
            a, b = w * xlo, w * xhi
            lo += min(a, b)
            hi += max(a, b)
        lo_all, hi_all = min(lo_all, lo * scale), max(hi_all, hi * scale)
    assert lo_all.denominator == 1 and hi_all.denominator == 1
    lo_c, hi_c = lo_all.numerator, hi_all.numerator
    W = 1
    while not (-(1 << (W - 1)) <= lo_c and hi_c <= (1 << (W - 1)) - 1):
        W += 1
    return Fmt(W, W - F, True)


# --------------------------------------------------------------------------
# Keras model and hls4ml config
# --------------------------------------------------------------------------

INPUT_NAME = "mlp2rtl_input"  # the Keras input layer of `mlp2rtl export-hls4ml`


def assign_hls_names(layers):
    """The names hls4ml 1.3.0's Keras 3 front end gives the layers (its UniqueName:
    a name already used gets _0, _1, ...; it starts from set('input'), i.e. the
    letters i, n, p, u, t, so a layer named `t` becomes `t_0`). The config must
    use these names, or hls4ml silently falls back to its default types."""
    used = set("input")

    def next_name(name):
        if name in used:
            i = 0
            while "%s_%d" % (name, i) in used:
                i += 1
            name = "%s_%d" % (name, i)
        used.add(name)
        return name

    next_name(INPUT_NAME)
    for L in layers:
        L.hls_name = next_name(L.name)


# --------------------------------------------------------------------------
# main
# --------------------------------------------------------------------------

def aborting_casts(layers):
    """The casts hls4ml's ap_fixed cannot do: a rounding mode other than TRN when
    every bit of the source lies below the destination's LSB (ap_fixed reads the
    rounding bit above the source's MSB and its C simulation aborts)."""
    out = []
    for L in layers:
        if L.type == "dense":
            src = L.acc_fmt
        elif L.table is not None:
            src = L.table[2]
        else:
            src = L.in_fmt
        dst = L.out_fmt
        if dst.rounding != "trn" and dst.frac <= -src.integer:
            out.append("layer %s: %s -> %s" % (L.name, src.q(), dst.ap()))
    return out


def compile_hls(model_path, workdir, backend, mlp2rtl):
    doc, in_fmt, n_in, layers = load_model(model_path)
    bad = aborting_casts(layers)
    if bad:
        raise PeerError("hls4ml's C simulation would abort on these casts (every source bit "
                        "below the destination's LSB, rounding other than TRN): " + "; ".join(bad))
    for L in layers:
        if L.type == "dense":
            if max(L.w_fmt.bits, L.b_fmt.bits if L.b_fmt else 0) > 53:
                raise PeerError("layer %s: formats wider than 53 bits do not pass through "
                                "Keras' float64 weights" % L.name)
        if L.out_fmt.bits > 53 or in_fmt.bits > 53:
            raise PeerError("formats wider than 53 bits do not pass through float64 values")
    if not mlp2rtl:
        raise PeerError("--mlp2rtl BIN is needed: the Keras model and hls4ml config are "
                        "written by `mlp2rtl export-hls4ml`")
    t0 = time.time()
    export_dir = os.path.join(workdir, "export")
    r = subprocess.run([mlp2rtl, "export-hls4ml", model_path, "-o", export_dir, "--force"],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise PeerError("mlp2rtl export-hls4ml failed: %s" % r.stderr.strip())
    assign_hls_names(layers)
    cfg, hmodel = convert(export_dir, output_dir=os.path.join(workdir, "prj"), backend=backend)
    if cfg["limits"]:
        raise PeerError("mlp2rtl export-hls4ml says hls4ml cannot express the model: %s"
                        % "; ".join(cfg["limits"]))
    check_types(hmodel, in_fmt, layers)
    for L in layers:
        if L.type == "dense":
            print("peer.py: accumulator %s %s%s" % (L.name, L.acc_fmt.q(), " (auto)" if L.acc_auto else ""),
                  file=sys.stderr)
    try:
        hmodel.compile()
    except Exception as e:
        raise PeerError("hls4ml could not compile the model (%s); the g++ messages are above" % e)
    t_compile = time.time() - t0
    return doc, in_fmt, n_in, layers, hmodel, t_compile


def check_types(hmodel, in_fmt, layers):
    """Every type hls4ml ends up with is the one this script derives from the model on its
    own (its own `auto` accumulator, table defaults, names): an independent check of the
    config `mlp2rtl export-hls4ml` wrote."""
    expect = {INPUT_NAME: {"result_t": in_fmt.plain().ap()}}
    for L in layers:
        want = {"result_t": L.out_fmt.ap()}
        if L.type == "dense":
            want.update({"weight_t": L.w_fmt.plain().ap(), "accum_t": L.acc_fmt.plain().ap()})
            if L.bias is not None:
                want["bias_t"] = L.b_fmt.plain().ap()
        if L.table is not None:
            want["table_t"] = L.table[2].ap()
            want["table_size"] = L.table[0]
        if L.type == "softmax":
            want.update({k: f.ap() for k, f in L.softmax.items()})
            want["table_size"] = L.softmax_size
        expect[L.hls_name] = want
    check_expected(hmodel, expect, who="peer.py")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("model")
    ap.add_argument("vectors", nargs="?", help="raw input codes, CSV")
    ap.add_argument("out", nargs="?", help="raw output codes, CSV (- for stdout)")
    ap.add_argument("--check-domain", action="store_true",
                    help="only say whether the model lies where hls4ml and the spec agree "
                         "(exit 0) or not (exit 3, reasons on stderr); needs no hls4ml")
    ap.add_argument("--backend", default="Vitis", choices=["Vitis", "Vivado"])
    ap.add_argument("--workdir", help="hls4ml project folder (default: a temporary one, removed)")
    ap.add_argument("--reference", help="raw outputs of `mlp2rtl sim --raw` to compare against")
    ap.add_argument("--mlp2rtl", help="mlp2rtl binary: writes the Keras model and hls4ml config "
                                      "(export-hls4ml) and runs the per-layer diagnosis of a mismatch")
    ap.add_argument("--print-types", action="store_true", help="print the hls4ml types per layer")
    args = ap.parse_args(argv)
    if args.check_domain:
        try:
            _, _, _, layers = load_model(args.model)
        except PeerError as e:
            print("peer.py: outside: %s" % e, file=sys.stderr)
            return 3
        bad = aborting_casts(layers)
        for b in bad:
            print("peer.py: outside: cast that aborts ap_fixed: %s" % b, file=sys.stderr)
        return 3 if bad or WARNINGS else 0
    if args.vectors is None or args.out is None:
        ap.error("VECTORS and OUT are required")
    # hls4ml and g++ talk on standard output: send all of that to stderr and
    # keep the real standard output for the codes (OUT = -).
    sys.stdout.flush()
    real_out = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)

    workdir = args.workdir or tempfile.mkdtemp(prefix="mlp2rtl-hls4ml-")
    try:
        t0 = time.time()
        doc, in_fmt, n_in, layers, hmodel, t_compile = compile_hls(args.model, workdir, args.backend, args.mlp2rtl)
        if args.print_types:
            for hl in hmodel.get_layers():
                print("  %-16s %-12s %s" % (hl.name, hl.class_name, ", ".join(
                    "%s=%s" % (k, ap_of_precision(v.precision)) for k, v in sorted(hl.types.items())
                    if hasattr(v, "precision") and hasattr(v.precision, "width"))), file=sys.stderr)
        import numpy as np
        rows = read_codes(args.vectors, n_in, args.vectors)
        X = to_values(rows, in_fmt, args.vectors)
        t1 = time.time()
        Y = hmodel.predict(np.ascontiguousarray(X))
        out_fmt = layers[-1].out_fmt
        n_out = layers[-1].units if layers[-1].type == "dense" else layers[-1].n_in
        codes = to_codes(Y, out_fmt, len(rows), n_out, "hls4ml output")
        t_pred = time.time() - t1
        text = "".join(",".join(str(c) for c in r) + "\n" for r in codes)
        if args.out == "-":
            real_out.write(text)
            real_out.flush()
        else:
            with open(args.out, "w") as f:
                f.write(text)
        print("peer.py: %s: %d vectors, hls4ml %s compile %.1f s, predict %.1f s, total %.1f s"
              % (doc.get("name"), len(rows), args.backend, t_compile, t_pred, time.time() - t0),
              file=sys.stderr)
        if args.reference:
            ref = read_codes(args.reference, n_out, args.reference)
            if len(ref) != len(codes):
                raise PeerError("reference has %d rows, hls4ml gave %d" % (len(ref), len(codes)))
            bad = [i for i in range(len(ref)) if ref[i] != codes[i]]
            print("peer.py: %s: %d of %d vectors differ from the reference"
                  % (doc.get("name"), len(bad), len(ref)), file=sys.stderr)
            if bad:
                diagnose(args.model, hmodel, in_fmt, layers, rows[bad[0]], bad[0], ref[bad[0]],
                         codes[bad[0]], args.mlp2rtl, workdir)
                return 1
        return 0
    except (PeerError, ProjectError) as e:
        print("peer.py: error: %s" % e, file=sys.stderr)
        return 2
    finally:
        if not args.workdir:
            shutil.rmtree(workdir, ignore_errors=True)


def diagnose(model_path, hmodel, in_fmt, layers, vec, index, ref_out, hls_out, mlp2rtl, workdir):
    """Print one mismatching vector layer by layer: hls4ml's trace next to
    mlp2rtl's reference on each prefix of the model."""
    import numpy as np
    p = sys.stderr
    print("first mismatch: vector %d (line %d), input codes %s" % (index, index + 1, vec), file=p)
    print("  input values [%s]" % ", ".join(decimal_text(in_fmt.value(c)) for c in vec), file=p)
    print("  mlp2rtl sim --raw: %s" % ref_out, file=p)
    print("  hls4ml:            %s" % hls_out, file=p)
    X = to_values([vec], in_fmt, "vector")
    try:
        _, trace = hmodel.trace(X)
    except Exception as e:  # trace is a diagnosis aid only
        print("  (hls4ml trace failed: %s)" % e, file=p)
        return
    doc = read_json(model_path)
    vec_file = os.path.join(workdir, "diag-vec.csv")
    with open(vec_file, "w") as f:
        f.write(",".join(str(c) for c in vec) + "\n")
    for k, L in enumerate(layers):
        t = trace.get(L.hls_name)
        width = L.units if L.type == "dense" else L.n_in
        hls_codes = None
        if t is not None:
            try:
                hls_codes = to_codes(t, L.out_fmt, 1, width, "trace %s" % L.name)[0]
            except (PeerError, ProjectError) as e:
                hls_codes = "not on the grid of %s: %s" % (L.out_fmt.ap(), e)
        ref_codes = None
        if mlp2rtl:
            sub = dict(doc)
            sub["layers"] = doc["layers"][: k + 1]
            sub.pop("output", None)
            sub_file = os.path.join(workdir, "diag-prefix-%d.json" % k)
            with open(sub_file, "w") as f:
                f.write(dump_json(sub))
            r = subprocess.run([mlp2rtl, "sim", sub_file, "--input", vec_file, "--raw"],
                               capture_output=True, text=True)
            ref_codes = ([int(v) for v in r.stdout.strip().split(",")] if r.returncode == 0
                         else "mlp2rtl failed: " + r.stderr.strip())
        same = hls_codes == ref_codes
        print("  layer %d %-12s %-9s %s" % (k, L.name, L.type, L.out_fmt.ap()), file=p)
        print("    mlp2rtl: %s" % (ref_codes,), file=p)
        print("    hls4ml:  %s%s" % (hls_codes, "" if same or ref_codes is None else "   <-- differs"),
              file=p)
        if not same and ref_codes is not None:
            diff = [j for j in range(width) if isinstance(hls_codes, list)
                    and isinstance(ref_codes, list) and hls_codes[j] != ref_codes[j]]
            print("  first differing layer: %s (units %s)" % (L.name, diff), file=p)
            if L.type == "dense":
                print("    accumulator %s%s" % (L.acc_fmt.plain().ap(), " (auto)" if L.acc_auto else ""),
                      file=p)
            break
    else:
        if ref_codes is not None:
            print("  every layer agrees on this vector when run alone", file=p)


if __name__ == "__main__":
    sys.exit(main())
