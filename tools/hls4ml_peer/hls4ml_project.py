#!/usr/bin/env python3
"""Build the Keras model of an `mlp2rtl export-hls4ml` folder and convert it with hls4ml 1.3.0.

    python3 build_hls4ml.py [--dir DIR] [--output-dir PRJ] [--backend Vitis|Vivado]
                            [--predict X.csv Y.csv] [--no-save]

In the folder (default: the script's own) it reads keras_model.json,
weights.json and hls4ml_config.json (all written by `mlp2rtl export-hls4ml`),
then:
  1. builds the Keras model and sets the weights, checking that every value
     is exactly the model's (float64);
  2. saves it as model.keras and model.h5 (unless --no-save);
  3. converts it with hls4ml using the config's hls_config (every type given
     per layer) and checks that hls4ml kept every type (no optimizer pass
     rewrote one); the project goes to PRJ (default hls4ml_prj/);
  4. with --predict: compiles it (g++) and runs hls4ml's bit-accurate C
     simulation on X.csv (raw input codes, one vector per line, as
     `mlp2rtl sim --raw` reads them), writing raw output codes to Y.csv
     (refusing any value off the output grid).

hls4ml_config.json says under "limits" where hls4ml cannot express the model;
they are printed as warnings. Needs hls4ml==1.3.0, keras==3.15.1 and jax
(KERAS_BACKEND=jax is set here). The same file is tools/hls4ml_peer/hls4ml_project.py
in the mlp2rtl repository, which the peer test imports.
"""

import argparse
import json
import os
import re
import sys
from fractions import Fraction

os.environ.setdefault("KERAS_BACKEND", "jax")
os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("JAX_ENABLE_X64", "1")  # float64 Keras weights stay float64
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")


class ProjectError(Exception):
    pass


_AP = re.compile(r"^ap_(u?)fixed<(\d+),(-?\d+)(?:,[A-Z_]+,[A-Z_]+)?>$")


class ApFormat:
    """The parts of an ap_fixed spelling needed to convert values and codes."""

    def __init__(self, text):
        m = _AP.match(text.replace(" ", ""))
        if not m:
            raise ProjectError("cannot read the format %r" % text)
        self.text = text
        self.signed = m.group(1) != "u"
        self.bits, self.integer = int(m.group(2)), int(m.group(3))
        self.frac = self.bits - self.integer
        self.min_code = -(1 << (self.bits - 1)) if self.signed else 0
        self.max_code = (1 << (self.bits - 1)) - 1 if self.signed else (1 << self.bits) - 1


def read_config(d):
    def load(name, **kw):
        path = os.path.join(d, name)
        try:
            with open(path) as f:
                return json.load(f, **kw)
        except (OSError, ValueError) as e:
            raise ProjectError("%s: %s (is this an `mlp2rtl export-hls4ml` folder?)" % (path, e))
    cfg = load("hls4ml_config.json")
    weights = load("weights.json", parse_float=Fraction, parse_int=Fraction)
    with open(os.path.join(d, "keras_model.json")) as f:
        keras_json = f.read()
    return cfg, weights, keras_json


def build_keras(d):
    """The Keras model with the exact weights (checked)."""
    import numpy as np
    import keras

    cfg, weights, keras_json = read_config(d)
    model = keras.models.model_from_json(keras_json)
    for layer in model.layers:
        w = weights.get(layer.name)
        if w is None:
            continue
        arrays = [np.array([[float(v) for v in row] for row in w["kernel"]], dtype=np.float64)]
        if "bias" in w:
            arrays.append(np.array([float(v) for v in w["bias"]], dtype=np.float64))
        layer.set_weights(arrays)
        got = layer.get_weights()
        for i, row in enumerate(w["kernel"]):
            for j, v in enumerate(row):
                if Fraction(float(got[0][i][j])) != v:
                    raise ProjectError("layer %s: kernel[%d][%d] = %s is not exact in the Keras "
                                       "model" % (layer.name, i, j, v))
        for j, v in enumerate(w.get("bias", [])):
            if Fraction(float(got[1][j])) != v:
                raise ProjectError("layer %s: bias[%d] = %s is not exact in the Keras model"
                                   % (layer.name, j, v))
    return cfg, model


def ap_of_precision(p):
    """hls4ml's precision object in the spelling of the config (modes written out)."""
    kind = "ap_fixed" if p.signed else "ap_ufixed"
    r = "AP_" + str(p.rounding_mode) if p.rounding_mode is not None else "AP_TRN"
    s = "AP_" + str(p.saturation_mode) if p.saturation_mode is not None else "AP_WRAP"
    return "%s<%d,%d,%s,%s>" % (kind, p.width, p.integer, r, s)


def check_types(hmodel, expect, who="hls4ml_config.json"):
    """Every type of `expect` ({hls layer name: {"result_t": ap, "weight_t": ap, ...,
    "table_size": N}}) is what hls4ml has after conversion."""
    seen = set()
    for hl in hmodel.get_layers():
        want = expect.get(hl.name)
        if want is None:
            continue
        seen.add(hl.name)
        for key, w in want.items():
            if key == "table_size":
                if int(hl.get_attr("table_size")) != int(w):
                    raise ProjectError("hls4ml layer %s: table_size %s, %s wants %s"
                                       % (hl.name, hl.get_attr("table_size"), who, w))
                continue
            t = hl.get_attr(key) if key != "result_t" else hl.get_output_variable().type
            if t is None:
                raise ProjectError("hls4ml layer %s has no %s" % (hl.name, key))
            got = ap_of_precision(t.precision if hasattr(t, "precision") else t)
            if got != w:
                raise ProjectError("hls4ml layer %s: %s is %s, %s wants %s"
                                   % (hl.name, key, got, who, w))
    missing = set(expect) - seen
    if missing:
        raise ProjectError("layers missing from the hls4ml model: %s" % sorted(missing))


def convert(d, output_dir=None, backend=None, save=False):
    """(config, hls4ml model) of the folder, converted and type-checked, not compiled."""
    import hls4ml

    cfg, kmodel = build_keras(d)
    if save:
        kmodel.save(os.path.join(d, "model.keras"))
        kmodel.save(os.path.join(d, "model.h5"))
    conv = dict(cfg["convert"])
    if backend:
        conv["backend"] = backend
    hmodel = hls4ml.converters.convert_from_keras_model(
        kmodel, hls_config=cfg["hls_config"], output_dir=output_dir or os.path.join(d, "hls4ml_prj"),
        backend=conv["backend"], io_type=conv["io_type"], project_name=conv["project_name"])
    check_types(hmodel, cfg["expect"])
    return cfg, hmodel


# --------------------------------------------------------------------------
# raw codes <-> real values
# --------------------------------------------------------------------------

def read_codes(path, width, where):
    rows = []
    with open(path) as f:
        for ln, line in enumerate(f, 1):
            s = line.strip()
            if not s:
                continue
            try:
                vals = [int(t.strip()) for t in s.split(",")]
            except ValueError:
                raise ProjectError("%s line %d: not a list of integer codes" % (where, ln))
            if len(vals) != width:
                raise ProjectError("%s line %d: %d values, expected %d"
                                   % (where, ln, len(vals), width))
            rows.append(vals)
    return rows


def to_codes(arr, fmt, n_rows, width, where):
    """Real values (float64) to raw codes of fmt, refusing any value off its grid."""
    import numpy as np
    a = np.asarray(arr, dtype=np.float64).reshape(n_rows, width)
    scaled = np.ldexp(a, fmt.frac)  # exact: a power-of-two scaling
    ok = np.isfinite(scaled) & (scaled == np.round(scaled)) & (np.abs(scaled) < 2.0 ** 63)
    if not ok.all():
        r, c = [int(v) for v in np.argwhere(~ok)[0]]
        raise ProjectError("%s row %d column %d: %r is not a value of %s"
                           % (where, r + 1, c, float(a[r, c]), fmt.text))
    codes = [[int(v) for v in row] for row in scaled.astype(np.int64)]
    for r, row in enumerate(codes):
        for c, v in enumerate(row):
            if not fmt.min_code <= v <= fmt.max_code:
                raise ProjectError("%s row %d column %d: code %d out of range of %s"
                                   % (where, r + 1, c, v, fmt.text))
    return codes


def to_values(rows, fmt, where):
    """Raw codes to exact real values (float64)."""
    import numpy as np
    for r, row in enumerate(rows):
        for c, v in enumerate(row):
            if not fmt.min_code <= v <= fmt.max_code:
                raise ProjectError("%s line %d: code %d out of range of %s"
                                   % (where, r + 1, v, fmt.text))
    if fmt.bits > 53:
        raise ProjectError("input format %s is wider than a double" % fmt.text)
    return np.ldexp(np.array(rows, dtype=np.float64).reshape(len(rows), -1), -fmt.frac)


def predict_codes(hmodel, cfg, rows, where):
    """Raw output codes of hls4ml's C simulation for raw input codes."""
    import numpy as np
    in_fmt = ApFormat(cfg["input"]["format"])
    out_fmt = ApFormat(cfg["output"]["format"])
    X = to_values(rows, in_fmt, where)
    Y = hmodel.predict(np.ascontiguousarray(X))
    return to_codes(Y, out_fmt, len(rows), int(cfg["output"]["size"]), "hls4ml output")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--dir", default=here, help="the export folder (default: this script's)")
    ap.add_argument("--output-dir", help="hls4ml project folder (default DIR/hls4ml_prj)")
    ap.add_argument("--backend", choices=["Vitis", "Vivado"], help="default: the config's")
    ap.add_argument("--predict", nargs=2, metavar=("X.csv", "Y.csv"),
                    help="compile and run the C simulation: raw input codes in, raw output "
                         "codes out ('-' for stdout)")
    ap.add_argument("--no-save", action="store_true", help="do not write model.keras / model.h5")
    args = ap.parse_args(argv)
    real_out = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)  # hls4ml and g++ talk on stdout; codes go to the real one
    try:
        cfg, hmodel = convert(args.dir, args.output_dir, args.backend, save=not args.no_save)
        for lim in cfg.get("limits", []):
            print("build_hls4ml: warning: hls4ml cannot express: %s" % lim, file=sys.stderr)
        if args.predict:
            x_csv, y_csv = args.predict
            rows = read_codes(x_csv, int(cfg["input"]["size"]), x_csv)
            try:
                hmodel.compile()
            except Exception as e:
                raise ProjectError("hls4ml could not compile the model (%s)" % e)
            codes = predict_codes(hmodel, cfg, rows, x_csv)
            text = "".join(",".join(str(c) for c in r) + "\n" for r in codes)
            if y_csv == "-":
                real_out.write(text)
                real_out.flush()
            else:
                with open(y_csv, "w") as f:
                    f.write(text)
            print("build_hls4ml: %s: %d vectors through hls4ml's C simulation -> %s"
                  % (cfg["model"], len(rows), y_csv), file=sys.stderr)
        return 0
    except ProjectError as e:
        print("build_hls4ml: error: %s" % e, file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
