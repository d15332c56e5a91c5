#!/usr/bin/env python3
"""hls4ml 1.3.0 on HGQ2 models, against `mlp2rtl sim` and HGQ2's own model.predict.

    python hgq2_peer.py --mlp2rtl BIN [--vectors 4000] [--seed 1] [--backend Vitis|Vivado]
                        [--train] [--raw-inputs] [--no-variants] [--types] [--keep DIR]
                        [MODEL.keras ...]

Runs in the hgq2-hls4ml venv (tools/mlp2rtl_export/tests/libs-venv.sh hgq2-hls4ml).
For each HGQ2 model (default: the .keras files of tools/mlp2rtl_export/tests/fixtures/hgq2,
then the fixtures that have a QUnaryFunctionLUT rebuilt with a homogeneous table, which
hls4ml can convert; with --train also the fixture models trained longer with a stronger
ebops term, as heavy_hgq2.py does):

  1. inputs: seeded normal samples (half at scale 2, half at scale 8, so that the
     saturating and wrapping input formats are reached) put through the model's own
     first quantizer, so that every value is exact in the input formats; then HGQ2's
     model.predict on them (float32, as HGQ2 computes);
  2. hls4ml: convert_from_keras_model(model, io_type='io_parallel', backend=...,
     bit_exact=True), no precision given (the bit-exact pass derives every type from
     the quantizers and the weights), then compile() (g++) and predict() on the inputs
     as float64 (the C simulation);
  3. mlp2rtl: `python -m mlp2rtl_export MODEL --name hgq2_NAME` and
     `mlp2rtl sim` on the same inputs as exact decimals.

Every output is compared as an exact rational. One line per model: vectors, and the
mismatching vectors of hls4ml against mlp2rtl, hls4ml against HGQ2 and mlp2rtl against
HGQ2; for a mismatch the first differing vector with the outputs of each side. A model
hls4ml refuses for its heterogeneous table gets a line saying so. A UnaryLUT whose input
type hls4ml narrowed below its table's index bits is named, and on a mismatch the model is
converted again with the table re-indexed for the narrowed type (docs/hls4ml.md). Exits 1
when mlp2rtl and HGQ2 differ, or hls4ml differs from them for any other reason.
"""

import argparse
import glob
import os
import shutil
import subprocess
import sys
import tempfile
import time
from fractions import Fraction

os.environ.setdefault("KERAS_BACKEND", "jax")
os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
EXPORT_DIR = os.path.join(ROOT, "tools", "mlp2rtl_export")
EXPORT_TESTS = os.path.join(EXPORT_DIR, "tests")
FIXTURES = os.path.join(EXPORT_TESTS, "fixtures", "hgq2")
sys.path.insert(0, EXPORT_DIR)

from mlp2rtl_export.core import exact_decimal  # noqa: E402


def first_quantizer(m):
    """The model's first quantizer: a leading Quantizer layer, else the first layer's
    input quantizer."""
    first = m.layers[0]
    if type(first).__name__ == "Quantizer":
        return first
    return first.iq


def raw_inputs(m, n, seed):
    import numpy as np
    rng = np.random.default_rng(seed)
    n_in = m.input_shape[-1]
    half = n // 2
    return np.concatenate([rng.normal(scale=2.0, size=(half, n_in)),
                           rng.normal(scale=8.0, size=(n - half, n_in))]).astype("float32")


def out_of_range(m, x):
    """For each vector, whether some element, put on its grid by the first quantizer's
    rounding, lies outside that element's range [-k 2^i, 2^i - 2^-f] (where the overflow
    mode, saturation or wrap-around, decides the value)."""
    import numpy as np
    from keras import ops
    q = first_quantizer(m).quantizer
    k, i, f = (np.broadcast_to(np.asarray(ops.convert_to_numpy(a), dtype=np.float64), x.shape)
               for a in q.kif)
    v = x.astype(np.float64) * 2.0 ** f
    code = np.floor(v) if q.round_mode.endswith("TRN") else np.floor(v + 0.5)
    val = code * 2.0 ** -f
    live = k + i + f > 0
    out = live & ((val < -k * 2.0 ** i) | (val > 2.0 ** i - 2.0 ** -f))
    return np.any(out, axis=1).tolist()


def make_inputs(m, n, seed):
    import numpy as np
    x = raw_inputs(m, n, seed)
    return np.asarray(first_quantizer(m)(x, training=False), dtype=np.float32)


HETEROGENEOUS_TABLE = "Heterogeneous table is not supported"


def homogeneous_table(m):
    """The same layers with every QUnaryFunctionLUT made with one table format for all
    elements (allow_heterogeneous_table=False; HGQ2's default is True, which hls4ml's
    converter refuses), untrained; None when the model has no such layer."""
    import keras
    cfg = m.get_config()
    changed = False
    for L in cfg["layers"]:
        c = L.get("config", {})
        if c.get("allow_heterogeneous_table"):
            c["allow_heterogeneous_table"] = False
            changed = True
    return keras.Sequential.from_config(cfg) if changed else None


def variant_models(seed, trained):
    """Models built with make_fixtures.hgq2_models' layers and its train_hgq2 recipe.
    Not trained longer: the fixtures with a QUnaryFunctionLUT (small, lead) rebuilt with a
    homogeneous table and trained as the fixtures are (4 epochs; small with make_fixtures'
    0-bit elements). trained: every fixture model but tiny (homogeneous tables) trained
    12 epochs with the ebops term at 1e-4, as heavy_hgq2.py trains them (fewer bits)."""
    import numpy as np
    import keras
    sys.path.insert(0, EXPORT_TESTS)
    from make_fixtures import hgq2_models, prune_some, train_hgq2
    keras.utils.set_random_seed(seed)
    rng = np.random.default_rng(seed)
    out = {}
    for name, m in hgq2_models().items():
        if name == "tiny":
            continue
        h = homogeneous_table(m)
        if trained:
            m = h or m
            for L in m.layers:
                if getattr(L, "_beta", None) is not None:
                    L._beta.assign(1e-4)
            out[name + "_trained"] = train_hgq2(m, rng, epochs=12)
        elif h is not None:
            h = train_hgq2(h, rng)
            if name == "small":
                prune_some(h)
            out[name + "_homtable"] = h
    return out


def write_decimal_csv(path, rows):
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        for row in rows:
            fh.write(",".join(exact_decimal(Fraction(float(v))) for v in row) + "\n")


def read_csv(path):
    with open(path, encoding="utf-8") as fh:
        return [[Fraction(v.strip()) for v in line.split(",")] for line in fh if line.strip()]


def exact_rows(a, n_out):
    import numpy as np
    a = np.asarray(a, dtype=np.float64).reshape(-1, n_out)
    return [[Fraction(float(v)) for v in row] for row in a.tolist()]


def mlp2rtl_side(mlp2rtl, keras_path, name, x, work):
    """The exporter's JSON of the model, and `mlp2rtl sim` on x (exact decimals)."""
    model_json = os.path.join(work, name + ".json")
    env = dict(os.environ, PYTHONPATH=EXPORT_DIR)
    o = subprocess.run([sys.executable, "-m", "mlp2rtl_export", keras_path, "--name", name,
                        "-o", model_json], capture_output=True, text=True, env=env)
    if o.returncode != 0:
        raise RuntimeError("mlp2rtl-export %s failed:\n%s" % (keras_path, o.stderr))
    xin = os.path.join(work, name + ".inputs.csv")
    yout = os.path.join(work, name + ".mlp2rtl.csv")
    write_decimal_csv(xin, x.tolist())
    o = subprocess.run([mlp2rtl, "sim", model_json, "--input", xin, "--output", yout],
                       capture_output=True, text=True)
    if o.returncode != 0:
        raise RuntimeError("mlp2rtl sim %s failed:\n%s" % (model_json, o.stderr))
    return read_csv(yout)


def hls4ml_convert(m, name, backend, work):
    import hls4ml
    return hls4ml.converters.convert_from_keras_model(
        m, output_dir=os.path.join(work, name + "_hls4ml"), project_name=name,
        backend=backend, io_type="io_parallel",
        hls_config={"Model": {"Precision": "fixed<16,6>", "ReuseFactor": 1,
                              "Strategy": "Latency"}},
        bit_exact=True)


def hls4ml_predict(h, x):
    import numpy as np
    h.compile()
    return h.predict(np.ascontiguousarray(x, dtype=np.float64))


def lut_input_kif(layer):
    """The (k, i, f) hls4ml's converter builds a QUnaryFunctionLUT's table for: the largest
    of its input quantizer's elements (as hgq2/unary_lut.py takes them)."""
    import numpy as np
    from keras import ops
    k, i, f = (np.asarray(ops.convert_to_numpy(a)) for a in layer.iq.quantizer.kif)
    live = k + i + f > 0
    k = int(np.max(k))
    i = int(np.max(np.where(live, i, -32)))
    f = int(np.max(np.where(live, f, -32)))
    return k, i, f


def narrowed_luts(h, m):
    """hls4ml's UnaryLUT layers whose input type has fewer bits than the table has index
    bits: [(layer, input type, table size, (k, i, f) the table was built for)]."""
    out = []
    for L in h.get_layers():
        if L.class_name != "UnaryLUT":
            continue
        t = L.get_input_variable().type.precision
        n = int(L.attributes["table_size"])
        if (1 << t.width) != n:
            out.append((L, t, n, lut_input_kif(m.get_layer(L.name))))
    return out


def reindex_luts(h, m):
    """Rewrite each narrowed UnaryLUT table so that the entry at the raw bits j of the
    narrowed input type holds the entry the table has for that value (the entries past
    2^width are never read)."""
    import numpy as np
    for L, t, n, (k, i, f) in narrowed_luts(h, m):
        old = np.array(L.attributes["table"].data)
        new = old.copy()
        frac = t.width - t.integer
        for j in range(1 << t.width):
            code = j - (1 << t.width) if t.signed and j >> (t.width - 1) else j
            wide = Fraction(code) * Fraction(2) ** (f - frac)  # the code in the table's format
            if wide.denominator != 1:
                raise RuntimeError("%s: input step finer than the table's" % L.name)
            new[j] = old[int(wide) % n]
        L.attributes["table"].data[...] = new


def hls4ml_types(h):
    return [(L.name, L.class_name, str(L.get_output_variable().type.precision))
            for L in h.get_layers()]


def count(a, b):
    """(mismatching vectors, index of the first)."""
    bad = [i for i, (u, v) in enumerate(zip(a, b)) if u != v]
    return len(bad), (bad[0] if bad else None)


def show(row):
    return "[" + ", ".join(exact_decimal(v) for v in row) + "]"


def run_model(m, keras_path, name, args, work):
    n_out = m.output_shape[-1]
    x = make_inputs(m, args.vectors, args.seed)
    y_hgq = exact_rows(m.predict(x, verbose=0), n_out)
    y_sim = mlp2rtl_side(args.mlp2rtl, keras_path, name, x, work)
    sq, sq_i = count(y_sim, y_hgq)
    try:
        h = hls4ml_convert(m, name, args.backend, work)
    except AssertionError as e:
        if HETEROGENEOUS_TABLE not in str(e):
            raise
        # a documented limit of hls4ml's converter, not a disagreement
        print("%s: %d vectors, hls4ml refuses the model (%s); mlp2rtl sim vs HGQ2 "
              "model.predict: %d mismatches" % (name, len(x), e, sq), flush=True)
        return 1 if sq else 0
    types = hls4ml_types(h)
    narrowed = narrowed_luts(h, m)
    y_hls = hls4ml_predict(h, x)
    y_hls = exact_rows(y_hls, n_out)
    if not (len(y_hgq) == len(y_sim) == len(y_hls) == len(x)):
        raise RuntimeError("%s: output counts differ: HGQ2 %d, mlp2rtl %d, hls4ml %d"
                           % (name, len(y_hgq), len(y_sim), len(y_hls)))
    hs, hs_i = count(y_hls, y_sim)
    hq, hq_i = count(y_hls, y_hgq)
    print("%s: %d vectors, hls4ml vs mlp2rtl sim: %d mismatches; hls4ml vs HGQ2 "
          "model.predict: %d; mlp2rtl sim vs HGQ2 model.predict: %d"
          % (name, len(x), hs, hq, sq), flush=True)
    first = next((i for i in (hs_i, hq_i, sq_i) if i is not None), None)
    if first is not None:
        print("  first differing vector #%d: input %s" % (first, show(
            [Fraction(float(v)) for v in x[first].tolist()])))
        print("    hls4ml       %s" % show(y_hls[first]))
        print("    mlp2rtl sim  %s" % show(y_sim[first]))
        print("    HGQ2 predict %s" % show(y_hgq[first]))
    if args.types or first is not None:
        for lname, cls, t in types:
            print("    hls4ml type  %-16s %-20s %s" % (lname, cls, t))
    explained = False
    for L, t, n, (k, i, f) in narrowed:
        print("  hls4ml UnaryLUT %s: %d-entry table built for its quantizer's input format "
              "(k, i, f) = (%d, %d, %d), indexed by the %d bits of its input type %s"
              % (L.name, n, k, i, f, t.width, t))
    h2 = None
    if narrowed and hs:
        # the same conversion with the tables re-indexed for the narrowed input types
        h2 = hls4ml_convert(m, name + "_reindexed", args.backend, work)
        reindex_luts(h2, m)
        y2 = exact_rows(hls4ml_predict(h2, x), n_out)
        rs, rs_i = count(y2, y_sim)
        print("  with the table%s re-indexed for the narrowed input: hls4ml vs mlp2rtl sim: "
              "%d mismatches" % ("s" if len(narrowed) > 1 else "", rs), flush=True)
        explained = rs == 0
    if args.raw_inputs:
        # the samples before the first quantizer: hls4ml's input type does that cast
        xr = raw_inputs(m, args.vectors, args.seed)
        yr_hgq = exact_rows(m.predict(xr, verbose=0), n_out)
        yr = exact_rows((h2 or h).predict(xr.astype("float64")), n_out)
        rr, rr_i = count(yr, yr_hgq)
        out = out_of_range(m, xr)
        bad = [u != v for u, v in zip(yr, yr_hgq)]
        print("  unquantized inputs%s: hls4ml vs HGQ2 model.predict: %d mismatches (%d vectors "
              "have an element outside the first quantizer's range; mismatches among them %d, "
              "among the others %d)"
              % (" (re-indexed table)" if h2 else "", rr, sum(out),
                 sum(o and e for o, e in zip(out, bad)),
                 sum(e and not o for o, e in zip(out, bad))), flush=True)
        if rr_i is not None:
            print("    first: input %s" % show([Fraction(float(v)) for v in xr[rr_i].tolist()]))
            print("      hls4ml       %s" % show(yr[rr_i]))
            print("      HGQ2 predict %s" % show(yr_hgq[rr_i]))
    return 1 if sq or (hs and not explained) else 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("models", nargs="*", help=".keras files (default: the HGQ2 fixtures)")
    ap.add_argument("--mlp2rtl", required=True, help="the mlp2rtl binary")
    ap.add_argument("--vectors", type=int, default=4000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--backend", default="Vitis", choices=("Vitis", "Vivado"))
    ap.add_argument("--no-variants", action="store_true",
                    help="only the .keras files, not the homogeneous-table variants")
    ap.add_argument("--train", action="store_true",
                    help="also the fixture models trained longer (heavy_hgq2.py's recipe)")
    ap.add_argument("--types", action="store_true", help="print hls4ml's types for every model")
    ap.add_argument("--raw-inputs", action="store_true",
                    help="also the samples before the first quantizer, hls4ml against HGQ2 "
                    "(mlp2rtl takes only exact inputs); reported, not counted")
    ap.add_argument("--keep", help="keep the work files (JSON, CSVs, hls4ml projects) here")
    args = ap.parse_args(argv)

    import keras
    import hgq  # noqa: F401  (registers HGQ2's layers for load_model)
    import hls4ml
    print("hgq2 %s, hls4ml %s, keras %s (%s), backend %s, io_parallel, bit_exact=True"
          % (version("hgq2"), hls4ml.__version__, keras.__version__, keras.backend.backend(),
             args.backend), flush=True)
    paths = args.models or sorted(glob.glob(os.path.join(FIXTURES, "*.keras")))
    work = args.keep or tempfile.mkdtemp(prefix="hgq2_peer_")
    os.makedirs(work, exist_ok=True)
    bad = 0
    try:
        for p in paths:
            t0 = time.time()
            name = "hgq2_" + os.path.splitext(os.path.basename(p))[0]
            m = keras.models.load_model(p, compile=False)
            bad += run_model(m, p, name, args, work)
            print("  (%.0f s)" % (time.time() - t0), flush=True)
        groups = ([] if args.no_variants or args.models else [False]) + ([True] if args.train else [])
        for trained in groups:
            for short, m in variant_models(args.seed, trained).items():
                t0 = time.time()
                name = "hgq2_" + short
                p = os.path.join(work, short + ".keras")
                m.save(p)
                m = keras.models.load_model(p, compile=False)
                bad += run_model(m, p, name, args, work)
                print("  (%.0f s)" % (time.time() - t0), flush=True)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    return 1 if bad else 0


def version(dist):
    from importlib.metadata import version as v
    return v(dist)


if __name__ == "__main__":
    sys.exit(main())
