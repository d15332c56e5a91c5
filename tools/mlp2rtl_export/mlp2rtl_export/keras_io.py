"""Keras `.keras` / `.h5` files (Dense, activations, QKeras QDense/QActivation) as a Net.

The files are read directly (zip + JSON + HDF5 through h5py), so neither
Keras, TensorFlow nor QKeras has to be installed. QKeras layers are mapped
the way hls4ml 1.3.0 maps them:

| QKeras | format | model layer |
|---|---|---|
| QDense kernel/bias `quantized_bits(b, i)` | `ap_fixed<b, i+1>` (values rounded to nearest, ties to even, saturated; `symmetric` drops the most negative code) | dense weight_quant / bias_quant |
| QDense kernel `quantized_bits(b, i, alpha='auto_po2')` (QDense's default) | the per-channel power-of-two scales folded: one format holding every channel's grid (po2_quantize) | dense weight_quant |
| QDense without bias_quantizer | the float32 biases kept exactly (exact_format), with a warning | dense bias_quant |
| QActivation / activation `quantized_bits(b, i)` | `ap_fixed<b, i+1, AP_RND_CONV, AP_SAT>` | linear (a cast) |
| `quantized_relu(b, i)` | `ap_ufixed<b, i, AP_RND_CONV, AP_SAT>` | relu |
| `quantized_tanh(b)` | `ap_fixed<b, 1, AP_RND_CONV, AP_SAT>` (`AP_SAT_SYM` if symmetric) | hard_tanh; tanh if `use_real_tanh` (hls4ml's table, or exact with --activation-semantics source) |
| `quantized_sigmoid(b)` with `use_real_sigmoid` | `ap_ufixed<b, 0, AP_RND_CONV, AP_SAT>` | sigmoid (the same choice of table) |

A softmax that ends the network (`Activation('softmax')`, `QActivation('softmax')`, a Dense
or QDense with `activation='softmax'`, `Softmax(axis=-1)`) becomes the model's softmax layer
(hls4ml's fixed-point one; its format comes from the options).  Everything else, a softmax
on another axis or followed by more layers included, is refused with the layer's name and
what is wrong.  Models with HGQ2
layers are read by hgq2_io (per-element formats).
"""

import ast
import io
import json
import re
import zipfile
from fractions import Fraction

from .core import ExportError
from .model import Dense, Net, Tail, after_tail, last_axis

PLAIN_ACTS = {"linear": "linear", "tanh": "tanh", "sigmoid": "sigmoid", "relu": "relu",
              "hard_tanh": "hard_tanh", None: "linear"}
# HGQ (v1) layer classes; HGQ2 layers are told by their module, registered name or
# 'hgq>' package (or these class names, which QKeras does not have)
HGQ1_CLASSES = ("HDense", "HQuantize", "HActivation", "HConv1D", "HConv2D", "PDropout",
                "Signature")
HGQ2_CLASSES = ("QEinsumDense", "QEinsumDenseBatchnorm", "QBatchNormDense", "QUnaryFunctionLUT",
                "Quantizer")
SKIPPED = ("InputLayer", "Dropout", "GaussianNoise", "GaussianDropout", "AlphaDropout")


def _h5py():
    try:
        import h5py
        import numpy  # noqa: F401
    except ImportError:
        raise ExportError("reading .keras / .h5 files needs h5py and numpy "
                          "(pip install 'mlp2rtl-export[keras]' or pip install h5py numpy)")
    return h5py


def read_keras(path):
    """A .keras (zip) or .h5 (legacy HDF5) Keras model as a Net."""
    try:
        with open(path, "rb") as fh:
            magic = fh.read(8)
    except OSError as e:
        raise ExportError("%s: cannot read: %s" % (path, e.strerror))
    if magic.startswith(b"PK"):
        try:
            z = zipfile.ZipFile(path)
            config = json.loads(z.read("config.json"))
            weights_blob = z.read("model.weights.h5")
        except (zipfile.BadZipFile, KeyError, ValueError) as e:
            raise ExportError("%s: not a .keras archive with config.json and "
                              "model.weights.h5 (%s)" % (path, e))
        h5py = _h5py()
        f = h5py.File(io.BytesIO(weights_blob), "r")
        layers = _config_layers(config, path)
        if _hgq2(layers, path):
            from .hgq2_io import read_hgq2
            if "layers" not in f:
                raise ExportError("%s: model.weights.h5 has no layers/ group" % path)
            return read_hgq2(path, layers, f["layers"], "keras")
        weights = _weights_v3(f, layers, path)
    elif magic == b"\x89HDF\r\n\x1a\n":
        h5py = _h5py()
        f = h5py.File(path, "r")
        if "model_config" not in f.attrs:
            raise ExportError("%s: HDF5 file without a model_config attribute (weights-only "
                              "files hold no architecture: save the whole model)" % path)
        mc = f.attrs["model_config"]
        config = json.loads(mc.decode() if isinstance(mc, bytes) else mc)
        layers = _config_layers(config, path)
        if _hgq2(layers, path):
            from .hgq2_io import read_hgq2
            return read_hgq2(path, layers, f["model_weights"] if "model_weights" in f else f,
                             "h5")
        weights = _weights_h5(f, layers, path)
    else:
        raise ExportError("%s: neither a .keras archive nor an HDF5 file" % path)
    return _to_net(path, layers, weights)


def _hgq2(layers, path):
    """True for a model with HGQ2 layers; HGQ (v1) layers are refused."""
    found = False
    for li, L in enumerate(layers):
        cls = L.get("class_name")
        module = str(L.get("module") or "")
        if cls in HGQ1_CLASSES or module.startswith("HGQ"):
            raise ExportError("%s: layer %d %r (%s): HGQ (v1) layers are not exported; "
                              "HGQ2 models are" % (path, li, L.get("config", {}).get("name"),
                                                   cls))
        registered = str(L.get("registered_name") or "").lower()
        package = str(L.get("_package") or "").lower()
        if module.lower().startswith("hgq") or registered.startswith("hgq") or \
                package.startswith("hgq") or cls in HGQ2_CLASSES:
            found = True
    return found


def _config_layers(config, path):
    cls = config.get("class_name")
    if cls not in ("Sequential", "Functional", "Model"):
        raise ExportError("%s: model class %r: only Sequential and single-chain functional "
                          "models are supported" % (path, cls))
    layers = config.get("config", {}).get("layers")
    if not isinstance(layers, list):
        raise ExportError("%s: the model config has no layer list" % path)
    for L in layers:
        # Keras 3 writes registered classes of other packages as 'package>Class'
        # (qkeras>QDense, hgq>QDense); the package is kept to recognise HGQ layers
        lcls = L.get("class_name")
        if isinstance(lcls, str) and ">" in lcls:
            pkg, _, base = lcls.rpartition(">")
            L["class_name"] = base
            L.setdefault("_package", pkg)
    if cls != "Sequential":
        prev = None
        for L in layers:
            inbound = sorted(set(_inbound_names(L.get("inbound_nodes", []))))
            if L.get("class_name") == "InputLayer":
                if prev is not None:
                    raise ExportError("%s: more than one input: only a single chain of layers is "
                                      "supported" % path)
            elif inbound != [prev]:
                raise ExportError("%s: layer %r takes %s, not the layer before it (%r): only a "
                                  "single chain of layers is supported"
                                  % (path, L.get("name", L.get("config", {}).get("name")),
                                     inbound or "no input", prev))
            prev = L.get("name", L.get("config", {}).get("name"))
    return layers


def _inbound_names(nodes):
    """Layer names a functional layer reads (Keras 2 lists and Keras 3 keras_history)."""
    out = []
    if isinstance(nodes, dict):
        if "keras_history" in nodes.get("config", {}):
            out.append(nodes["config"]["keras_history"][0])
        else:
            for v in nodes.values():
                out += _inbound_names(v)
    elif isinstance(nodes, list):
        if len(nodes) >= 3 and isinstance(nodes[0], str) and isinstance(nodes[1], int):
            out.append(nodes[0])
        else:
            for v in nodes:
                out += _inbound_names(v)
    return out


def _snake(name):
    s = re.sub(r"(.)([A-Z][a-z]+)", r"\1_\2", name)
    return re.sub(r"([a-z0-9])([A-Z])", r"\1_\2", s).lower()



def name_groups(root):
    """The groups of an .h5 weight file by base name: `dense`, `dense_1`, ... under "dense",
    each list of (index, group name) in index order (Keras 3 numbers repeated names)."""
    groups = {}
    for gname in root:
        m = re.match(r"^(.*?)(?:_(\d+))?$", gname)
        groups.setdefault(m.group(1), []).append((int(m.group(2) or 0), gname))
    for v in groups.values():
        v.sort()
    return groups

def _weights_v3(f, layers, path):
    """Kernel/bias per weighted layer of a .keras archive: the groups under `layers`
    (Keras 3) or `_layer_checkpoint_dependencies` (Keras 2.13/2.14) are named after the
    snake-case class with a numeric suffix; taken in the order of that suffix."""
    root = None
    for key in ("layers", "_layer_checkpoint_dependencies"):
        if key in f:
            root = f[key]
            break
    if root is None:
        raise ExportError("%s: model.weights.h5 has neither layers/ nor "
                          "_layer_checkpoint_dependencies/" % path)
    groups = name_groups(root)
    taken = {}
    out = {}
    for L in layers:
        if L.get("class_name") not in ("Dense", "QDense"):
            continue
        base = _snake(L["class_name"])
        cands = groups.get(base, [])
        k = taken.get(base, 0)
        name = L.get("config", {}).get("name")
        if k >= len(cands):
            raise ExportError("%s: no weights for layer %r in model.weights.h5 (groups: %s)"
                              % (path, name, ", ".join(sorted(root))))
        taken[base] = k + 1
        vars_ = root[cands[k][1]].get("vars")
        arrays = [vars_[key][()] for key in sorted(vars_, key=int)] if vars_ is not None else []
        out[name] = arrays
    return out


def _weights_h5(f, layers, path):
    mw = f["model_weights"] if "model_weights" in f else f
    out = {}
    for L in layers:
        if L.get("class_name") not in ("Dense", "QDense"):
            continue
        name = L.get("config", {}).get("name")
        if name not in mw:
            raise ExportError("%s: no weights for layer %r" % (path, name))
        g = mw[name]
        wn = [n.decode() if isinstance(n, bytes) else str(n) for n in g.attrs.get("weight_names", [])]
        arrays = []
        for n in wn:
            arrays.append(g[n][()])
        out[name] = arrays
    return out


# --------------------------------------------------------------------------
# QKeras quantizers
# --------------------------------------------------------------------------

def _quantizer(q, where):
    """A QKeras quantizer (serialized dict, or a string such as
    'quantized_bits(8, 0, alpha=1)') as (class name, config dict)."""
    if q is None:
        return None
    if isinstance(q, dict):
        cls = q.get("class_name")
        if isinstance(cls, str) and ">" in cls:
            cls = cls.rpartition(">")[2]  # Keras 3: 'qkeras>quantized_bits'
        cfg = dict(q.get("config", {}))
        return cls, cfg
    if isinstance(q, str):
        s = q.strip()
        if "(" not in s:
            return s, {}
        try:
            tree = ast.parse(s, mode="eval").body
            if not isinstance(tree, ast.Call) or not isinstance(tree.func, ast.Name):
                raise ValueError
            args = [ast.literal_eval(a) for a in tree.args]
            kw = {k.arg: ast.literal_eval(k.value) for k in tree.keywords}
        except (SyntaxError, ValueError):
            raise ExportError("%s: cannot read the quantizer %r" % (where, q))
        names = {"quantized_bits": ["bits", "integer", "symmetric", "keep_negative", "alpha"],
                 "quantized_relu": ["bits", "integer", "use_sigmoid", "negative_slope"],
                 "quantized_tanh": ["bits", "use_stochastic_rounding", "symmetric",
                                    "use_real_tanh"],
                 "quantized_sigmoid": ["bits", "symmetric", "use_real_sigmoid"]}
        cls = tree.func.id
        order = names.get(cls, [])
        if len(args) > len(order):
            raise ExportError("%s: quantizer %r has more positional arguments than known"
                              % (where, q))
        cfg = dict(zip(order, args))
        cfg.update(kw)
        return cls, cfg
    raise ExportError("%s: cannot read the quantizer %r" % (where, q))


def _bits(cfg, where, cls):
    b = cfg.get("bits")
    if not isinstance(b, int) or b < 1:
        raise ExportError("%s: %s needs an integer number of bits, got %r" % (where, cls, b))
    return b


def weight_format(q, where):
    """(format text, symmetric) of a QDense kernel/bias quantizer."""
    cls, cfg = q
    if cls != "quantized_bits":
        raise ExportError("%s: quantizer %s is not supported for weights (only quantized_bits)"
                          % (where, cls))
    b = _bits(cfg, where, cls)
    i = cfg.get("integer", 0)
    alpha = cfg.get("alpha")
    if alpha not in (None, 1, 1.0, "1"):
        raise ExportError("%s: quantized_bits alpha=%r scales the weights by a float; only "
                          "alpha=1 (or None) and alpha='auto_po2' have a fixed-point format: "
                          "retrain with one of those" % (where, alpha))
    if not cfg.get("keep_negative", True):
        raise ExportError("%s: quantized_bits with keep_negative=False: hls4ml maps it to a "
                          "signed format that QKeras does not use; not exported" % where)
    if b == i or b - 1 - i < -64:
        raise ExportError("%s: quantized_bits(%d, %d) has no fractional part hls4ml maps to "
                          "ap_fixed" % (where, b, i))
    return "ap_fixed<%d,%d>" % (b, i + 1), bool(cfg.get("symmetric", False))


def is_po2_alpha(q):
    return q is not None and q[0] == "quantized_bits" and q[1].get("alpha") in ("auto_po2",)


def po2_quantize(kernel_f32, q, where):
    """The weights QKeras' quantized_bits(alpha='auto_po2') computes from a kernel.

    QKeras (qkeras-v3 1.3.0 and qkeras 0.9.0, quantized_bits.__call__) scales each
    output channel by a power of two s_j found by five least-squares steps in float32,
    and rounds |w| / (s_j 2^integer) half up to an integer code z limited to
    2^(bits-1) - 1; the weight is z * s_j * 2^integer.  The scales are computed here
    with the same float32 operations; the codes and weights then exactly.  Returns
    (kernel as Fractions [in][out], format text, exponents e_j of s_j)."""
    import numpy as np
    cls, cfg = q
    b = _bits(cfg, where, cls)
    i = int(cfg.get("integer", 0))
    for key in ("elements_per_scale", "scale_axis"):
        if cfg.get(key) not in (None, [], -1 if key == "scale_axis" else None):
            raise ExportError("%s: quantized_bits(alpha='auto_po2') with %s=%r is not "
                              "supported (one scale per output channel only)"
                              % (where, key, cfg.get(key)))
    if cfg.get("freeze_scale"):
        raise ExportError("%s: quantized_bits(alpha='auto_po2', freeze_scale=True) is not "
                          "supported" % where)
    if cfg.get("use_stochastic_rounding"):
        raise ExportError("%s: quantized_bits with use_stochastic_rounding is not supported"
                          % where)
    if not cfg.get("keep_negative", True):
        raise ExportError("%s: quantized_bits(alpha='auto_po2', keep_negative=False) is not "
                          "supported" % where)
    symmetric = bool(cfg.get("symmetric", False))
    if not symmetric:
        raise ExportError("%s: QKeras implements alpha='auto_po2' only for symmetric "
                          "quantized_bits" % where)
    f32 = np.float32
    eps = f32(1e-7)  # keras.backend.epsilon()
    x = np.asarray(kernel_f32, dtype=f32)
    if x.ndim != 2:
        raise ExportError("%s: auto_po2 folding needs a 2-D kernel" % where)
    m_i = f32(2.0) ** f32(i)
    x = (x / m_i).astype(f32)
    levels = (2 ** (b - 1) - 1) * 2
    half = f32(levels / 2)
    ln2 = f32(np.log(f32(2.0)))

    def po2(v):
        with np.errstate(divide="ignore", invalid="ignore"):
            e = np.round((np.log((v + eps).astype(f32)).astype(f32) / ln2).astype(f32))
        return (f32(2.0) ** e.astype(f32)).astype(f32)

    def codes(scale):
        v = np.floor((np.abs(x) / scale).astype(f32) + f32(0.5)).astype(f32)
        return (np.sign(x) * np.where(v < half, v, half)).astype(f32)

    scale = ((np.max(np.abs(x), axis=0, keepdims=True) * f32(2)).astype(f32) / f32(levels)
             ).astype(f32)
    scale = po2(scale)
    lo, hi = cfg.get("min_po2_exponent"), cfg.get("max_po2_exponent")
    for _ in range(5):
        z = codes(scale)
        qx = np.mean((x * z).astype(f32), axis=0, keepdims=True, dtype=f32)
        qq = np.mean((z * z).astype(f32), axis=0, keepdims=True, dtype=f32)
        scale = po2((qx / (qq + eps)).astype(f32))
        if lo is not None or hi is not None:
            scale = np.clip(scale, None if lo is None else f32(2.0 ** lo),
                            None if hi is None else f32(2.0 ** hi)).astype(f32)
    exps = []
    for s in scale[0].tolist():
        fr = Fraction(s)
        e = fr.numerator.bit_length() - 1 if fr >= 1 else -(fr.denominator.bit_length() - 1)
        if fr <= 0 or Fraction(2) ** e != fr:
            raise ExportError("%s: auto_po2 scale %r is not a power of two" % (where, s))
        exps.append(e)
    zmax = 2 ** (b - 1) - 1
    kernel = []
    for row in np.asarray(kernel_f32, dtype=f32).tolist():
        out = []
        for j, w in enumerate(row):
            step = Fraction(2) ** (exps[j] + i)
            a = abs(Fraction(w)) / step
            z = min(int(a + Fraction(1, 2)), zmax)  # floor(a + 1/2), a >= 0
            out.append((z if w >= 0 else -z) * step)
        kernel.append(out)
    emin, emax = min(exps), max(exps)
    width = b + emax - emin
    if width > 64:
        raise ExportError("%s: the auto_po2 scales range from 2^%d to 2^%d: the folded "
                          "weights need %d bits, more than 64" % (where, emin, emax, width))
    return kernel, "ap_fixed<%d,%d>" % (width, emax + i + b), exps


def exact_format(values, where, what):
    """The smallest signed fixed-point format holding every value exactly."""
    frac = 0
    mag = 0
    for v in values:
        k = v.denominator.bit_length() - 1
        frac = max(frac, k)
    for v in values:
        mag = max(mag, abs(v * 2 ** frac))
    code_bits = int(mag).bit_length() + 1  # sign
    bits = max(code_bits, 2)
    if bits > 64:
        raise ExportError("%s: the float %s need %d bits to be kept exactly (more than 64); "
                          "give their format with --layer or --bias-quant" % (where, what, bits))
    return "ap_fixed<%d,%d>" % (bits, bits - frac)


def activation_of(q, where):
    """(model layer type, format text, table) of a QKeras activation quantizer."""
    cls, cfg = q
    if cls == "quantized_bits":
        b = _bits(cfg, where, cls)
        i = int(cfg.get("integer", b - 1))
        if cfg.get("alpha") not in (None, 1, 1.0, "1"):
            raise ExportError("%s: quantized_bits alpha=%r as an activation is not supported"
                              % (where, cfg.get("alpha")))
        if not cfg.get("keep_negative", True):
            raise ExportError("%s: quantized_bits with keep_negative=False as an activation: "
                              "hls4ml maps it to a signed format QKeras does not use"
                              % where)
        if cfg.get("symmetric"):
            raise ExportError("%s: symmetric quantized_bits as an activation has no "
                              "hls4ml format" % where)
        return "linear", "ap_fixed<%d,%d,AP_RND_CONV,AP_SAT>" % (b, i + 1), None
    if cls == "quantized_relu":
        b = _bits(cfg, where, cls)
        i = int(cfg.get("integer", b - 1))
        if cfg.get("negative_slope", 0) not in (0, 0.0):
            raise ExportError("%s: quantized_relu with negative_slope (leaky relu) is not "
                              "supported" % where)
        if cfg.get("relu_upper_bound") is not None:
            raise ExportError("%s: quantized_relu with relu_upper_bound is not supported" % where)
        if cfg.get("use_sigmoid"):
            raise ExportError("%s: quantized_relu with use_sigmoid is not supported" % where)
        return "relu", "ap_ufixed<%d,%d,AP_RND_CONV,AP_SAT>" % (b, i), None
    if cls == "quantized_tanh":
        b = _bits(cfg, where, cls)
        ovf = "AP_SAT_SYM" if cfg.get("symmetric") else "AP_SAT"
        fmt = "ap_fixed<%d,1,AP_RND_CONV,%s>" % (b, ovf)
        if cfg.get("use_real_tanh"):
            return "tanh", fmt, "hls4ml"
        return "hard_tanh", fmt, None
    if cls == "quantized_sigmoid":
        b = _bits(cfg, where, cls)
        if cfg.get("symmetric"):
            raise ExportError("%s: quantized_sigmoid(symmetric=True) never outputs 0, which "
                              "no unsigned saturating format expresses; not exported" % where)
        if not cfg.get("use_real_sigmoid"):
            raise ExportError("%s: quantized_sigmoid without use_real_sigmoid is hls4ml's "
                              "hard sigmoid, which the model format does not have" % where)
        return "sigmoid", "ap_ufixed<%d,0,AP_RND_CONV,AP_SAT>" % b, "hls4ml"
    raise ExportError("%s: QKeras activation %s is not supported (quantized_bits, "
                      "quantized_relu, quantized_tanh, quantized_sigmoid with use_real_sigmoid)"
                      % (where, cls))


# --------------------------------------------------------------------------
# layers to a Net
# --------------------------------------------------------------------------

def is_softmax(act):
    """True for the activation 'softmax' as Keras and QKeras write it (a name, or a
    serialized Keras activation function)."""
    if isinstance(act, dict):
        act = act.get("config", act.get("class_name")) if act.get("class_name") in (
            "function", "softmax") else act.get("class_name")
    return act == "softmax"


def softmax_tail(L, dense, where):
    """The Tail of a softmax layer (Activation/QActivation('softmax'), Softmax(axis=-1))."""
    if not dense:
        raise ExportError("%s: a softmax before the first dense layer is not supported"
                          % where)
    if L.get("class_name") == "Softmax":
        last_axis(L.get("config", {}).get("axis", -1), where, "Softmax")
    return Tail("softmax", where)


def _to_net(path, layers, weights):
    dense = []
    leading = None  # a QActivation before the first dense: the input's format
    tail = None  # the softmax that ends the network
    for li, L in enumerate(layers):
        cls = L.get("class_name")
        cfg = L.get("config", {})
        name = cfg.get("name", "?")
        where = "%s: layer %d %r (%s)" % (path, li, name, cls)
        if cls in SKIPPED:
            continue
        after_tail(tail, where)
        if cls == "Softmax" or (cls in ("Activation", "QActivation") and
                                is_softmax(cfg.get("activation"))):
            tail = softmax_tail(L, dense, where)
            continue
        if cls in ("Dense", "QDense"):
            arrays = weights.get(name, [])
            use_bias = cfg.get("use_bias", True)
            if len(arrays) != (2 if use_bias else 1):
                raise ExportError("%s: expected %s, found %d arrays"
                                  % (where, "kernel and bias" if use_bias else "a kernel",
                                     len(arrays)))
            k = arrays[0]
            if k.ndim != 2 or k.shape[1] != cfg.get("units", k.shape[1]):
                raise ExportError("%s: kernel of shape %s does not match units=%r"
                                  % (where, tuple(k.shape), cfg.get("units")))
            kernel = [[_exact(v, where, "kernel[%d][%d]" % (i, j)) for j, v in enumerate(row)]
                      for i, row in enumerate(k.tolist())]
            bias = None
            if use_bias:
                bias = [_exact(v, where, "bias[%d]" % j) for j, v in enumerate(arrays[1].tolist())]
            D = Dense(kernel, bias, "linear", where)
            act = cfg.get("activation", "linear")
            if cls == "QDense":
                kq = _quantizer(cfg.get("kernel_quantizer"), where + " kernel_quantizer")
                if kq is None:
                    raise ExportError("%s: QDense without kernel_quantizer" % where)
                if is_po2_alpha(kq):
                    D.float_kernel = kernel
                    D.kernel, D.weight_fmt, exps = po2_quantize(
                        k, kq, where + " kernel_quantizer")
                    D.po2_scales = exps
                else:
                    D.weight_fmt, D.weight_symmetric = weight_format(
                        kq, where + " kernel_quantizer")
                bq = _quantizer(cfg.get("bias_quantizer"), where + " bias_quantizer")
                if bq is not None and bias is not None:
                    if is_po2_alpha(bq):
                        raise ExportError("%s bias_quantizer: alpha='auto_po2' on a bias is "
                                          "not supported" % where)
                    D.bias_fmt, D.bias_symmetric = weight_format(bq, where + " bias_quantizer")
                elif bias is not None:
                    # QKeras adds the float bias as it is
                    D.bias_fmt = exact_format(bias, where, "biases")
                    D.bias_unquantized = True
            if is_softmax(act):
                tail = Tail("softmax", where)
                act = "linear"
            _set_act(D, act, where)
            dense.append(D)
            continue
        if cls in ("Activation", "QActivation", "ReLU"):
            act = "relu" if cls == "ReLU" else cfg.get("activation")
            if cls == "ReLU" and (cfg.get("max_value") is not None or cfg.get("negative_slope")
                                  or cfg.get("threshold")):
                raise ExportError("%s: ReLU with max_value/negative_slope/threshold is not "
                                  "supported" % where)
            if not dense:
                if cls == "QActivation":
                    q = _quantizer(act, where)
                    t, fmt, _ = activation_of(q, where)
                    if t != "linear":
                        raise ExportError("%s: an activation before the first dense layer "
                                          "is not supported (only quantized_bits, which sets "
                                          "the input format)" % where)
                    leading = fmt
                    continue
                raise ExportError("%s: an activation before the first dense layer is not "
                                  "supported" % where)
            D = dense[-1]
            if D.act != "linear" or D.act_fmt is not None:
                raise ExportError("%s: two activations in a row after dense layer %d are not "
                                  "supported" % (where, len(dense)))
            _set_act(D, act, where)
            continue
        raise ExportError("%s: layer class %s is not supported (Dense, Activation, ReLU, "
                          "Dropout, QDense, QActivation; Softmax at the end)" % (where, cls))
    net = Net(path, dense)
    net.tail = tail
    if leading is not None:
        # hls4ml casts the input with the QActivation's format (rnd_conv, sat); the raw
        # input words of the model are that format, so the cast is the identity
        net.input_fmt = re.sub(r",AP_RND_CONV,AP_SAT>$", ">", leading)
    return net


def _set_act(D, act, where):
    if isinstance(act, dict) or (isinstance(act, str) and "(" in act) or \
            (isinstance(act, str) and act.startswith("quantized_")):
        q = _quantizer(act, where)
        t, fmt, table = activation_of(q, where)
        D.act, D.act_fmt, D.act_table = t, fmt, table
        # the quantizer's own arithmetic: the exact function rounded to its format
        D.act_exact_semantics = table is not None
        return
    if act not in PLAIN_ACTS:
        raise ExportError("%s: activation %r is not supported (linear, tanh, sigmoid, relu, "
                          "hard_tanh, or a QKeras quantizer)" % (where, act))
    D.act = PLAIN_ACTS[act]


def _exact(v, where, what):
    f = float(v)
    if f != f or f in (float("inf"), float("-inf")):
        raise ExportError("%s: %s = %r is not finite" % (where, what, v))
    return Fraction(f)
