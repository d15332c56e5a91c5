"""HGQ2 models (`.keras`, Keras 3 `.h5`) as a Net with per-element formats.

HGQ2 (hgq2 0.2.0) learns a fixed-point format per element: every weight, every bias and
every input element of a layer has its own keep_negative k, integer bits i (without the
sign) and fractional bits f, fixed<k, i, f> = `ap_fixed<k+i+f, k+i>` (k = 1) or
`ap_ufixed<i+f, i>` (k = 0); k+i+f <= 0 is an element that is constant zero.  The file is
read directly (HGQ2 is not imported): the layer configs from the model config, the float
weights and every quantizer's k/b/i/f variables from the weights.

| HGQ2 | model layer |
|---|---|
| the first layer's input quantizer (iq) | `input.quant`, one format per element |
| `QDense`, `QEinsumDense` of the form `...i,ij->...j` | dense: the kernel and bias quantized as HGQ2 does (kq, bq, per weight), written exactly in one format wide enough for all (weight_quant, bias_quant) |
| the activation of a QDense (`relu`, `linear`) | relu, or nothing |
| the input quantizer of the next layer, an output quantizer (oq), a `Quantizer` layer | a cast with one format per element: the dense layer's `result_quant`, a relu's `quant`, or a `quantize` layer |
| `QUnaryFunctionLUT` with `relu` or `linear` | its iq, the relu, its oq |
| a Keras `Activation('softmax')` / `Softmax` ending the model | softmax (hls4ml's, formats from the options) |

HGQ2 computes in float32: its sums equal the exact ones while they need at most 24
significant bits (a warning names the layers where they can need more).  Everything else
(tanh/sigmoid and other functions HGQ2 evaluates in float32 before its quantizer, float
or scaled quantizers, batch-norm fusion, convolutions, ...) is refused naming the layer.
"""

import re
from fractions import Fraction

from .core import ExportError
from .keras_io import is_softmax, name_groups, softmax_tail
from .model import Dense, Net, after_tail

HGQ_DENSE = ("QDense", "QEinsumDense")
SKIPPED = ("InputLayer", "Dropout", "GaussianNoise", "GaussianDropout", "AlphaDropout")
ROUNDING = {"TRN": "trn", "TRN_ZERO": "trn_zero", "RND": "rnd", "RND_ZERO": "rnd_zero",
            "RND_INF": "rnd_inf", "RND_MIN_INF": "rnd_min_inf", "RND_CONV": "rnd_conv"}
OVERFLOW = {"WRAP": "wrap", "SAT": "sat", "SAT_SYM": "sat_sym"}
SUBS = ("iq", "kq", "bq", "oq")


def _np():
    import numpy as np
    return np


def _snake(name):
    s = re.sub(r"(.)([A-Z][a-z]+)", r"\1_\2", name)
    return re.sub(r"([a-z0-9])([A-Z])", r"\1_\2", s).lower()


# --------------------------------------------------------------------------
# the variables of each layer
# --------------------------------------------------------------------------

def _quantizer_conf(obj, where):
    """The QuantizerConfig dict of a serialized iq_conf/kq_conf/... (None when absent)."""
    if obj is None:
        return None
    if isinstance(obj, dict) and "config" in obj and obj.get("class_name") == "QuantizerConfig":
        obj = obj["config"]
    if not isinstance(obj, dict) or "q_type" not in obj:
        raise ExportError("%s: cannot read the quantizer config %r" % (where, obj))
    return obj


def _var_names(conf):
    """The order Keras 3 saves a fixed-point quantizer's variables in (.keras): the
    variables created trainable first, then the others, each in creation order."""
    wrap = str(conf.get("overflow_mode", "")).upper() == "WRAP"
    if conf["q_type"] == "kbi":
        return ["b"] + ([] if wrap else ["i"]) + ["k"] + (["i", "i_decay_speed"] if wrap else [])
    return ([] if wrap else ["i"]) + ["f", "k"] + (["i", "i_decay_speed"] if wrap else [])


def _v3_layer_vars(group, L, where):
    """{'vars': {name: array}, 'iq': {...}, ...} of one layer of a .keras archive."""
    cfg = L.get("config", {})
    out = {}
    own = group.get("vars")
    arrays = [own[key][()] for key in sorted(own, key=int)] if own is not None else []
    names = []
    if L["class_name"] in HGQ_DENSE:
        names = ["kernel"]
        if (cfg.get("use_bias", True) if L["class_name"] == "QDense"
                else cfg.get("bias_axes") is not None):
            names.append("bias")
    out["vars"] = dict(zip(names, arrays))
    subs = [(s, s + "_conf") for s in SUBS]
    if L["class_name"] == "Quantizer":
        subs = [("quantizer", "config")]
    for sub, key in subs:
        if sub not in group:
            continue
        conf = _quantizer_conf(cfg.get(key), "%s %s" % (where, key))
        if conf is None:
            continue
        g = group[sub]
        g = g["quantizer"] if "quantizer" in g else g
        v = g.get("vars")
        qarrays = [v[key][()] for key in sorted(v, key=int)] if v is not None else []
        if conf["q_type"] not in ("kbi", "kif"):
            out[sub] = {}
            continue
        qn = _var_names(conf)
        if len(qarrays) != len(qn):
            raise ExportError("%s: quantizer %s has %d variables, expected %d (%s)"
                              % (where, sub, len(qarrays), len(qn), ", ".join(qn)))
        d = dict(zip(qn, qarrays))
        if str(d["k"].dtype) != "uint8":
            raise ExportError("%s: quantizer %s: the variables are not in the expected order "
                              "(k is %s, not uint8)" % (where, sub, d["k"].dtype))
        out[sub] = d
    return out


def _v3_vars(root, layers, path):
    groups = name_groups(root)
    taken, out = {}, {}
    for li, L in enumerate(layers):
        cls = L.get("class_name")
        if cls in SKIPPED or cls in ("Activation", "ReLU"):
            continue
        base = _snake(cls)
        cands = groups.get(base, [])
        k = taken.get(base, 0)
        if k >= len(cands):
            continue  # a layer without variables
        taken[base] = k + 1
        where = "%s: layer %d %r (%s)" % (path, li, L.get("config", {}).get("name"), cls)
        out[li] = _v3_layer_vars(root[cands[k][1]], L, where)
    return out


def _h5_vars(mw, layers, path):
    out = {}
    for li, L in enumerate(layers):
        name = L.get("config", {}).get("name")
        if name not in mw:
            continue
        g = mw[name]
        d = {"vars": {}}
        for n in g.attrs.get("weight_names", []):
            n = n.decode() if isinstance(n, bytes) else str(n)
            parts = n.split("/")
            var = parts[-1].split(":")[0]
            sub = None
            for p in parts[:-1]:
                for s in SUBS:
                    if p == "%s_%s" % (name, s):  # the quantizer's own name
                        sub = s
                if sub is None and p.startswith("fixed_point_quantizer"):
                    sub = "quantizer"
            d.setdefault(sub or "vars", {})[var] = g[n][()]
        out[li] = d
    return out


# --------------------------------------------------------------------------
# quantizers
# --------------------------------------------------------------------------

class Quant:
    """One HGQ2 fixed-point quantizer: k, i, f per element (integers, numpy arrays of the
    shape of the quantized tensor) and HGQ2's inference arithmetic on float32 values."""

    def __init__(self, conf, vars_, shape, where):
        np = _np()
        self.where = where
        qt = conf.get("q_type")
        if qt not in ("kbi", "kif"):
            raise ExportError("%s: a %r quantizer is not a fixed-point format (only HGQ2's "
                              "kbi and kif quantizers are exported)" % (where, qt))
        for key in ("scaler", "affine"):
            if conf.get(key) is not None:
                raise ExportError("%s: a quantizer with %s=%r computes a scaled value, which "
                                  "has no fixed-point format" % (where, key, conf[key]))
        if conf.get("bw_mapper") is not None:
            raise ExportError("%s: a quantizer with a custom bw_mapper is not supported"
                              % where)
        rm = str(conf.get("round_mode", "")).upper()
        if rm.startswith("S_"):
            rm = rm[2:]  # stochastic rounding only while training
        om = str(conf.get("overflow_mode", "")).upper()
        if rm not in ROUNDING:
            raise ExportError("%s: rounding mode %r is not supported" % (where, rm))
        if om not in OVERFLOW:
            raise ExportError("%s: overflow mode %r is not supported (WRAP, SAT, SAT_SYM)"
                              % (where, om))
        self.round_mode, self.overflow_mode = rm, om
        self.is_weight = bool(conf.get("is_weight", False))
        self.trainable = bool(conf.get("trainable", True))
        self.q_type = qt

        def get(name):
            if name not in vars_:
                raise ExportError("%s: the quantizer's variable %r is missing (has %s)"
                                  % (where, name, ", ".join(sorted(vars_)) or "none"))
            a = np.asarray(vars_[name])
            try:
                return np.broadcast_to(a, shape)
            except ValueError:
                raise ExportError("%s: the quantizer's %s has shape %s, the tensor %s"
                                  % (where, name, a.shape, tuple(shape)))
        f32 = np.float32
        # HGQ2 rounds the stored bit counts half to even
        k = get("k").astype(f32)
        if qt == "kbi":
            b = np.round(get("b").astype(f32))
            i = np.round(get("i").astype(f32))
            f = (b - i).astype(f32)
        else:
            i = np.round(get("i").astype(f32))
            f = np.round(get("f").astype(f32))
        self.k, self.i, self.f = k, i, f

    def _round(self, x, f):
        """x rounded to 2^-f with the quantizer's mode, in float32 as HGQ2 does."""
        np = _np()
        f32 = np.float32
        scale = (f32(2.0) ** f).astype(f32)
        y = (x * scale).astype(f32)
        rm = self.round_mode
        half = f32(0.5)
        if rm == "TRN":
            q = np.floor(y)
        elif rm == "RND":
            q = np.floor(y + half)
        elif rm == "RND_CONV":
            q = np.round(y)
        elif rm == "TRN_ZERO":
            q = np.floor(np.abs(y)) * np.sign(y)
        elif rm == "RND_ZERO":
            q = -np.floor(-np.abs(y) + half) * np.sign(y)
        elif rm == "RND_MIN_INF":
            q = -np.floor(-y + half)
        else:  # RND_INF
            q = np.floor(np.abs(y) + half) * np.sign(y)
        return (q.astype(f32) / scale).astype(f32)

    def apply(self, x):
        """HGQ2's quantizer in inference on a float32 array (weights and biases)."""
        np = _np()
        f32 = np.float32
        x = np.asarray(x, dtype=f32)
        k, i, f = self.k, self.i, self.f
        if self.overflow_mode == "WRAP" and self.trainable and self.is_weight and \
                (self.q_type == "kif" or self.round_mode == "RND"):
            return self._round(x, f)  # HGQ2 only rounds these
        i2 = np.maximum(i, -f)
        two = f32(2.0)
        if self.overflow_mode != "WRAP":
            eps = (two ** (-f)).astype(f32)
            hi = ((two ** i2).astype(f32) - eps).astype(f32)
            lo = (-(two ** i2).astype(f32) * k).astype(f32) if self.overflow_mode == "SAT" \
                else (-hi * k).astype(f32)
            x = np.where(x > hi, hi, np.where(x < lo, lo, x)).astype(f32)
        x = self._round(x, f)
        if self.overflow_mode == "WRAP":
            bk = (i2 + k).astype(f32)
            bias = (k * two ** (bk - 1)).astype(f32)
            x = (np.mod((x + bias).astype(f32), (two ** bk).astype(f32)) - bias).astype(f32)
        return np.where(k + i + f > 0, x, f32(0)).astype(f32)

    def formats(self, modes=True):
        """One format spelling per element of a 1-D data-path quantizer."""
        np = _np()
        if self.is_weight and self.overflow_mode == "WRAP":
            raise ExportError("%s: a weight quantizer (is_weight) with WRAP on the data path: "
                              "HGQ2 rounds there without wrapping, which no format expresses"
                              % self.where)
        k, i, f = (np.asarray(a).reshape(-1).astype(int).tolist() for a in (self.k, self.i, self.f))
        out = []
        rnd = "AP_" + self.round_mode
        ovf = "AP_" + self.overflow_mode
        for ke, ie, fe in zip(k, i, f):
            bits = ke + ie + fe
            if bits <= 0 or (self.overflow_mode == "SAT_SYM" and ke == 1 and bits == 1):
                out.append("UQ0.0")  # constant zero (SAT_SYM of one signed bit is 0 too)
                continue
            kind = "ap_fixed" if ke else "ap_ufixed"
            integer = ke + ie
            if modes:
                out.append("%s<%d,%d,%s,%s>" % (kind, bits, integer, rnd, ovf))
            else:
                out.append("%s<%d,%d>" % (kind, bits, integer))
        return out


def holding_format(values, where, what):
    """The narrowest format holding every value (Fractions) exactly: fractional bits of
    the finest non-zero value, signed when one is negative."""
    nz = [v for v in values if v != 0]
    frac = max((v.denominator.bit_length() - 1 for v in nz), default=0)
    lo, hi = (min(nz), max(nz)) if nz else (Fraction(0), Fraction(0))
    scale = Fraction(2) ** frac
    cmax, cmin = int(hi * scale), int(lo * scale)
    if cmin < 0:
        bits = max(max(cmax, 0).bit_length() + 1, (-cmin - 1).bit_length() + 1, 2)
        text = "ap_fixed<%d,%d>"
    else:
        bits = max(cmax.bit_length(), 1)
        text = "ap_ufixed<%d,%d>"
    if bits > 64:
        raise ExportError("%s: the %s need %d bits to be held exactly (more than 64)"
                          % (where, what, bits))
    return text % (bits, bits - frac)


# --------------------------------------------------------------------------
# the chain
# --------------------------------------------------------------------------

def _einsum_dense(cfg, where):
    """Units of a QEinsumDense that is a dense layer ('...i,ij->...j', bias on j)."""
    eq = str(cfg.get("equation", "")).replace(" ", "")
    m = re.match(r"^([a-z.]*)([a-z]),([a-z])([a-z])->([a-z.]*)([a-z])$", eq)
    if not m or m.group(2) != m.group(3) or m.group(4) != m.group(6) or \
            m.group(1) != m.group(5) or m.group(2) in m.group(1) or m.group(4) in m.group(1):
        raise ExportError("%s: QEinsumDense equation %r is not a dense layer "
                          "('...i,ij->...j')" % (where, cfg.get("equation")))
    bias_axes = cfg.get("bias_axes")
    if bias_axes not in (None, m.group(4)):
        raise ExportError("%s: QEinsumDense bias_axes %r: only a bias per unit (%r) is a dense "
                          "layer's" % (where, bias_axes, m.group(4)))
    shape = cfg.get("output_shape")
    units = shape[-1] if isinstance(shape, (list, tuple)) else shape
    if isinstance(shape, (list, tuple)) and len(shape) != 1:
        raise ExportError("%s: QEinsumDense output_shape %r: only one axis of units"
                          % (where, shape))
    return units


def _act_of(name, where):
    if name in (None, "linear"):
        return None
    if name == "relu":
        return "relu"
    raise ExportError("%s: activation %r: HGQ2 computes it in float32 before the next "
                      "quantizer, which the model format cannot reproduce bit for bit (only "
                      "relu and linear are exported)" % (where, name))


def is_hgq(L):
    module = str(L.get("module") or "").lower()
    registered = str(L.get("registered_name") or "").lower()
    package = str(L.get("_package") or "").lower()
    return module.startswith("hgq") or registered.startswith("hgq") or package.startswith("hgq")


def read_hgq2(path, layers, h5root, kind):
    """The Net of an HGQ2 model; h5root: the `layers` group (.keras) or `model_weights`."""
    np = _np()
    for li, L in enumerate(layers):  # the classes first: their variables are read by class
        cls = L.get("class_name")
        if cls not in HGQ_DENSE + SKIPPED + ("QUnaryFunctionLUT", "Quantizer") and \
                not (cls in ("Activation", "ReLU", "Softmax") and not is_hgq(L)):
            _refuse("%s: layer %d %r (%s)" % (path, li, L.get("config", {}).get("name", "?"),
                                              cls), cls)
    allvars = _v3_vars(h5root, layers, path) if kind == "keras" else \
        _h5_vars(h5root, layers, path)
    ops = []  # ("cast", formats, where) | ("relu", None, where) | ("dense", Dense, where)
    width = None
    tail = None  # a Keras softmax ending the model
    for li, L in enumerate(layers):
        cls = L.get("class_name")
        cfg = L.get("config", {})
        name = cfg.get("name", "?")
        where = "%s: layer %d %r (%s)" % (path, li, name, cls)
        V = allvars.get(li, {"vars": {}})
        if cls not in SKIPPED:
            after_tail(tail, where)
        if not is_hgq(L) and (cls == "Softmax" or (cls == "Activation" and
                                                   is_softmax(cfg.get("activation")))):
            tail = softmax_tail(L, [op for op in ops if op[0] == "dense"], where)
            continue
        if cls in SKIPPED:
            if cls == "InputLayer":
                shape = cfg.get("batch_shape") or cfg.get("batch_input_shape")
                if shape and len(shape) != 2:
                    raise ExportError("%s: input of shape %s: only vectors are supported"
                                      % (where, shape))
                if shape:
                    width = shape[-1]
            continue

        def quant(sub, key, shape):
            conf = _quantizer_conf(cfg.get(key), "%s %s" % (where, key))
            if conf is None or sub not in V:
                raise ExportError("%s: quantizer %s is enabled but not found in the file"
                                  % (where, sub))
            return Quant(conf, V[sub], shape, "%s %s" % (where, sub))

        if cls in HGQ_DENSE:
            if cls == "QDense":
                units = cfg.get("units")
                use_bias = cfg.get("use_bias", True)
            else:
                units = _einsum_dense(cfg, where)
                use_bias = cfg.get("bias_axes") is not None
            kern = V["vars"].get("kernel")
            if kern is None:
                raise ExportError("%s: no kernel for the layer in the file" % where)
            if kern.ndim != 2 or kern.shape[1] != units:
                raise ExportError("%s: kernel %s does not match %s units"
                                  % (where, None if kern is None else kern.shape, units))
            n_in = kern.shape[0]
            if width is not None and width != n_in:
                raise ExportError("%s: kernel has %d inputs, the layer before %d"
                                  % (where, n_in, width))
            if cfg.get("enable_iq", True):
                iq = quant("iq", "iq_conf", (1, n_in))
                ops.append(("cast", iq.formats(), where + " iq"))
            kq = quant("kq", "kq_conf", kern.shape)
            qk = kq.apply(kern)
            kernel = [[Fraction(float(v)) for v in row] for row in qk.tolist()]
            bias = None
            if use_bias:
                b = V["vars"].get("bias")
                if b is None or b.shape != (units,):
                    raise ExportError("%s: bias %s does not match %s units"
                                      % (where, None if b is None else b.shape, units))
                bq = quant("bq", "bq_conf", b.shape)
                bias = [Fraction(float(v)) for v in bq.apply(b).tolist()]
            D = Dense(kernel, bias, "linear", where)
            D.float_kernel = [[Fraction(float(v)) for v in row] for row in kern.tolist()]
            D.weight_fmt = holding_format([v for row in kernel for v in row], where, "weights")
            if bias is not None:
                D.bias_fmt = holding_format(bias, where, "biases")
            D.zero_weights = int(np.sum(qk == 0))
            ops.append(("dense", D, where))
            act = _act_of(cfg.get("activation"), where)
            if act:
                ops.append((act, None, where))
            if cfg.get("enable_oq", False):
                ops.append(("cast", quant("oq", "oq_conf", (1, units)).formats(), where + " oq"))
            width = units
            continue
        if cls == "QUnaryFunctionLUT":
            act = _act_of(cfg.get("activation"), where)
            if width is None:
                raise ExportError("%s: the width of its input is not known" % where)
            if cfg.get("enable_iq", True):
                ops.append(("cast", quant("iq", "iq_conf", (1, width)).formats(), where + " iq"))
            if act:
                ops.append((act, None, where))
            if cfg.get("enable_oq", True):
                ops.append(("cast", quant("oq", "oq_conf", (1, width)).formats(), where + " oq"))
            continue
        if cls == "Quantizer":
            if width is None:
                raise ExportError("%s: the width of its input is not known" % where)
            conf = _quantizer_conf(cfg.get("config"), where)
            q = Quant(conf, V.get("quantizer", {}), (1, width), where)
            ops.append(("cast", q.formats(), where))
            continue
        if cls in ("Activation", "ReLU") and not is_hgq(L):
            if cls == "ReLU" and (cfg.get("max_value") is not None or cfg.get("negative_slope")
                                  or cfg.get("threshold")):
                raise ExportError("%s: ReLU with max_value/negative_slope/threshold is not "
                                  "supported" % where)
            act = "relu" if cls == "ReLU" else _act_of(cfg.get("activation"), where)
            if act:
                ops.append((act, None, where))
            continue
        _refuse(where, cls)
    net = _chain(path, ops)
    net.tail = tail
    return net


def _refuse(where, cls):
    why = {"QBatchNormDense": "its batch-norm fusion rescales the kernel in float32",
           "QEinsumDenseBatchnorm": "its batch-norm fusion rescales the kernel in float32",
           "QAffinedUnaryFunctionLUT": "it scales and shifts its input in float32",
           "QSoftmax": "its tables and quantizers are HGQ2's own, not hls4ml's "
                       "nnet::softmax of the model format (end the model with Keras' "
                       "Activation('softmax') for that one)",
           "Dense": "a float layer in a quantized model has no formats"}.get(cls)
    raise ExportError("%s: layer class %s is not exported%s (HGQ2: QDense, QEinsumDense "
                      "as a dense layer, QUnaryFunctionLUT with relu/linear, Quantizer, "
                      "relu)" % (where, cls, ": " + why if why else ""))


def _elementwise(ops):
    """Element-wise ops as model layers: a relu takes the cast after it as its format."""
    post, j = [], 0
    while j < len(ops):
        t, fmt, _ = ops[j]
        if t == "relu":
            q = None
            if j + 1 < len(ops) and ops[j + 1][0] == "cast":
                q = ops[j + 1][1]
                j += 1
            post.append(("relu", q))
        else:
            post.append(("quantize", fmt))
        j += 1
    return post


def _chain(path, ops):
    """The Net of the ops: the first cast before the first dense layer gives the input
    format (the layers after it, up to the dense one, stay layers); the casts and relus
    after each dense layer its result format and the layers after it."""
    dense_at = [k for k, op in enumerate(ops) if op[0] == "dense"]
    if not dense_at:
        raise ExportError("%s: no QDense layer found" % path)
    lead = ops[:dense_at[0]]
    input_fmt = None
    pre = []
    if lead:
        if lead[0][0] != "cast":
            raise ExportError("%s: %s: a %s before any quantizer: the input format is not "
                              "known" % (path, lead[0][2], lead[0][0]))
        input_fmt = [re.sub(r",AP_[A-Z_]+,AP_[A-Z_]+>$", ">", t) for t in lead[0][1]]
        if all(t == "UQ0.0" for t in input_fmt):
            raise ExportError("%s: %s: every input element has 0 bits" % (path, lead[0][2]))
        pre = _elementwise(lead[1:])
    dense = []
    for n, k in enumerate(dense_at):
        D = ops[k][1]
        end = dense_at[n + 1] if n + 1 < len(dense_at) else len(ops)
        after = ops[k + 1:end]
        if after and after[0][0] == "cast":
            D.result_fmt = after[0][1]
            after = after[1:]
        D.post = _elementwise(after)
        dense.append(D)
    net = Net(path, dense)
    net.input_fmt = input_fmt
    net.pre = pre
    _float32_notes(net)
    return net


def _float32_notes(net):
    """Warn where HGQ2's float32 arithmetic can differ from the exact one: a layer's sums
    need more than float32's 24 significant bits, or a cast that adds 0.5 before its floor
    (RND and the other round-to-nearest modes but RND_CONV) or wraps sees values that need
    more; the exact value's reachable interval per element decides."""
    for where, what in float32_risks(net):
        net.warnings.append("%s: %s; HGQ2 computes in float32 (24 significant bits), so "
                            "model.predict may differ from the exact arithmetic here"
                            % (where, what))


def _bits_of(m):
    """The number of bits of the integer magnitude m >= 0 (a Fraction is rounded up)."""
    m = Fraction(m)
    return (m.numerator // m.denominator + (1 if m.denominator > 1 else 0)).bit_length()


def _cast_risk(vals, fmts, where, out):
    """The values (lo, hi, frac of their grid) per element after a cast, noting in `out`
    the elements whose float32 cast can round."""
    from .core import parse_quant
    fmts = fmts if isinstance(fmts, list) else [fmts] * len(vals)
    res, bad = [], []
    for e, ((lo, hi, F), f) in enumerate(zip(vals, fmts)):
        if f.bits == 0:
            res.append((Fraction(0), Fraction(0), 0))
            continue
        M = max(abs(lo), abs(hi))
        scaled = M * Fraction(2) ** f.frac  # |v| * 2^f
        need = 0
        if f.rounding not in ("trn", "rnd_conv", "trn_zero"):
            # floor(y + 0.5) with y = v 2^f on the grid 2^(f - F)
            g = min(f.frac - F, -1)
            need = _bits_of((scaled + 1) * Fraction(2) ** -g)
        if f.overflow == "wrap":
            need = max(need, _bits_of(scaled + 1))
        if need > 24:
            bad.append(e)
        res.append((f.code_value(f.min_code), f.code_value(f.max_code), f.frac))
    if bad:
        out.append((where, "the cast of element%s %s can see values needing more than 24 "
                    "significant bits" % ("s" if len(bad) > 1 else "",
                                          ", ".join(map(str, bad[:8])) +
                                          (", ..." if len(bad) > 8 else ""))))
    return res


def float32_risks(net):
    """[(where, what)]: the places where HGQ2's float32 arithmetic can round."""
    from .core import parse_fmt, parse_quant
    out = []
    if net.input_fmt is None:
        return out
    n = len(net.layers[0].kernel)
    fmts = parse_quant(net.input_fmt, "input format", n)
    vals = [(f.code_value(f.min_code), f.code_value(f.max_code), f.frac) if f.bits > 0
            else (Fraction(0), Fraction(0), 0) for f in fmts]

    def steps(vals, ops, where, size):
        for t, text in ops:
            if t == "relu":
                vals = [(max(lo, 0), max(hi, 0), F) for lo, hi, F in vals]
            if text is not None:
                vals = _cast_risk(vals, parse_quant(text, where, size), "%s (%s)" % (where, t),
                                  out)
        return vals

    vals = steps(vals, net.pre, "%s: before the first dense layer" % net.source, n)
    for L in net.layers:
        units = len(L.kernel[0])
        wf = parse_fmt(L.weight_fmt, L.where).frac
        live = [F for lo, hi, F in vals if (lo, hi) != (0, 0)]
        F = wf + max(live, default=0)
        if L.bias is not None:
            F = max(F, parse_fmt(L.bias_fmt, L.where).frac)
        acc, widest = [], 0
        for j in range(units):
            lo = hi = L.bias[j] if L.bias is not None else Fraction(0)
            tot = abs(lo)
            for i, (xl, xh, _) in enumerate(vals):
                w = L.kernel[i][j]
                a, b = w * xl, w * xh
                lo += min(a, b)
                hi += max(a, b)
                tot += max(abs(a), abs(b))
            acc.append((lo, hi, F))
            # every partial sum is bounded by the sum of the terms' magnitudes
            widest = max(widest, _bits_of(tot * Fraction(2) ** F))
        if widest > 24:
            out.append((L.where, "its sums can need %d significant bits" % widest))
        vals = acc
        if L.result_fmt is not None:
            vals = _cast_risk(vals, parse_quant(L.result_fmt, L.where, units),
                              "%s (result)" % L.where, out)
        vals = steps(vals, L.post or [], L.where, units)
    return out
