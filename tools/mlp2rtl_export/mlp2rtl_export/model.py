"""The network every reader produces, and its quantization into model.json v1.

A reader (float-weights JSON, Keras, QKeras, PyTorch) turns its source into a
`Net`: a list of `Dense` layers holding exact float weights (Fractions) and the
activation that follows each, plus what the source says about formats (QKeras
quantizers) and names. `build_model` quantizes it with the options and writes
the model file's text.
"""

from fractions import Fraction

from .core import (
    ACTIVATIONS, MODEL_FORMAT, ExportError, Num, check_name, check_unique, dump_json,
    exact_decimal, parse_fmt, parse_quant, parse_table, quant_text, quantize, sanitize_name,
    to_fraction,
)

LAYER_KEYS = ("weight", "bias", "accum", "result", "act")


class Dense:
    """One dense layer and the activation after it.

    kernel: [inputs][units] Fractions; bias: [units] Fractions or None;
    act: one of ACTIVATIONS (`linear` with act_fmt set becomes a linear layer
    that casts); formats from the source (None: take the options'):
    weight_fmt, bias_fmt, act_fmt (format spellings), act_table ('hls4ml',
    'none' or None for the --table option); weight_symmetric/bias_symmetric:
    the most negative code is not used (QKeras symmetric quantizers)."""

    def __init__(self, kernel, bias, act, where):
        self.kernel, self.bias, self.act, self.where = kernel, bias, act, where
        self.weight_fmt = self.bias_fmt = self.act_fmt = self.act_table = None
        self.weight_symmetric = self.bias_symmetric = False
        self.result_fmt = None  # the dense result's format, where the source gives it
        self.bias_unquantized = False  # a quantized layer whose bias the source keeps in float
        self.po2_scales = None  # exponents of folded per-channel power-of-two scales
        # the float weights before the source's own quantizer (for the summary only)
        self.float_kernel = None
        # act_table is hls4ml's, and the source's own arithmetic is the exact function
        # rounded to act_fmt (QKeras quantized_tanh/sigmoid with the real function)
        self.act_exact_semantics = False
        # the element-wise layers after the dense one, where the source gives them as a
        # list [(type, format spelling, a list of them, or None)]; replaces act/act_fmt
        self.post = None


class Tail:
    """The layer that ends a classifier, after the last dense layer and its activation:
    kind 'softmax' (over the last axis) or 'argmax' (the index of the largest logit);
    `where` names the source layer for messages."""

    def __init__(self, kind, where):
        self.kind, self.where = kind, where


SOFTMAX_DEFAULT_QUANT = "ap_fixed<16,6>"  # hls4ml's default precision
SOFTMAX_IMPLEMENTATIONS = ("stable", "latency")
SOFTMAX_DEFAULT_TABLE_SIZE = 1024


def last_axis(axis, where, what, rank=2):
    """Refuse a softmax/argmax that is not over the feature axis of a [batch, features]
    tensor (axis -1, or rank - 1; a list of that one axis)."""
    a = axis
    if isinstance(a, (list, tuple)) and len(a) == 1:
        a = a[0]
    if isinstance(a, bool) or not isinstance(a, int) or a not in (-1, rank - 1):
        raise ExportError("%s: %s over axis %r: only the last axis (-1, the features of a "
                          "[batch, features] tensor) is supported" % (where, what, axis))


def after_tail(tail, where):
    """Refuse a layer that follows the softmax/argmax ending the network."""
    if tail is not None:
        raise ExportError("%s: comes after the %s of %s: a %s must end the network (it is "
                          "the model's last layer)" % (where, tail.kind, tail.where, tail.kind))


class Net:
    def __init__(self, source, layers, inputs=None, outputs=None, normalization=None,
                 input_fmt=None):
        self.source = source
        self.layers = layers
        self.inputs = inputs          # raw input names or None
        self.outputs = outputs        # raw output names or None
        self.normalization = normalization  # {"a": [...], "b": [...]} of numbers, or None
        self.input_fmt = input_fmt    # a format spelling the source implies (QKeras), or None;
        # a list of spellings: one per input element (HGQ2)
        # element-wise layers before the first dense one [(type, format spelling or list)]
        self.pre = []
        self.warnings = []
        self.notes = []  # what the export did on request (printed, not warnings)
        self.tail = None  # a Tail: the softmax or argmax ending the network, or None


def check_chain(layers, source):
    """Every kernel rectangular, widths chaining, every value finite."""
    width = None
    for li, L in enumerate(layers):
        k = L.kernel
        if not k or not k[0]:
            raise ExportError("%s: kernel has no %s" % (L.where, "inputs" if not k else "units"))
        units = len(k[0])
        for i, row in enumerate(k):
            if len(row) != units:
                raise ExportError("%s: kernel row %d has %d values, row 0 has %d"
                                  % (L.where, i, len(row), units))
        if width is not None and len(k) != width:
            raise ExportError("%s: kernel has %d input rows but the previous layer has %d units"
                              % (L.where, len(k), width))
        if L.bias is not None and len(L.bias) != units:
            raise ExportError("%s: bias has %d values, the kernel %d units"
                              % (L.where, len(L.bias), units))
        if L.act not in ACTIVATIONS:
            raise ExportError("%s: activation %r is not supported (supported: %s)"
                              % (L.where, L.act, ", ".join(ACTIVATIONS)))
        width = units
    if not layers:
        raise ExportError("%s: no dense layer found" % source)
    return width


def fold_normalization(net, a_vals=None, b_vals=None):
    """x_net = a*x_raw + b folded into the first layer:
    kernel'[i][j] = a_i*kernel[i][j]; bias'_j = bias_j + sum_i b_i*kernel[i][j]."""
    first = net.layers[0]
    n_in = len(first.kernel)
    if a_vals is None or b_vals is None:
        norm = net.normalization
        if not isinstance(norm, dict) or "a" not in norm or "b" not in norm:
            raise ExportError("%s: --fold-normalization needs a and b (x_net = a*x_raw + b): "
                              "give --norm-a and --norm-b, or a source with normalization.a/.b"
                              % net.source)
        a_vals = a_vals if a_vals is not None else norm["a"]
        b_vals = b_vals if b_vals is not None else norm["b"]
    a = _numbers(a_vals, n_in, "%s: normalization a" % net.source)
    b = _numbers(b_vals, n_in, "%s: normalization b" % net.source)
    units = len(first.kernel[0])
    k = first.kernel
    bias = first.bias if first.bias is not None else [Fraction(0)] * units
    first.bias = [bias[j] + sum((b[i] * k[i][j] for i in range(n_in)), Fraction(0))
                  for j in range(units)]
    first.kernel = [[a[i] * k[i][j] for j in range(units)] for i in range(n_in)]


def _numbers(v, n, where):
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise ExportError("%s: expected a list of %d numbers, got %s"
                          % (where, n, "a list of %d" % len(v) if isinstance(v, (list, tuple))
                             else type(v).__name__))
    out = []
    for i, x in enumerate(v):
        if isinstance(x, Fraction):
            out.append(x)
        elif isinstance(x, str):
            try:
                out.append(Fraction(x))
            except ValueError:
                raise ExportError("%s[%d]: %r is not a number" % (where, i, x))
        else:
            out.append(to_fraction(x, "%s[%d]" % (where, i)))
    return out


def parse_layer_overrides(items):
    """--layer NAME:key=FMT[,key=FMT...] (keys: weight, bias, accum, result, act)."""
    out = {}
    for item in items or []:
        name, sep, rest = item.partition(":")
        if not sep or not name.strip() or not rest.strip():
            raise ExportError("--layer %r: expected NAME:key=FORMAT[;key=FORMAT...] "
                              "(keys %s), e.g. fc2:result=Q18.6" % (item, ", ".join(LAYER_KEYS)))
        d = out.setdefault(name.strip(), {})
        for part in _split_top(rest):
            key, eq, fmt = part.partition("=")
            key = key.strip()
            if not eq or key not in LAYER_KEYS:
                raise ExportError("--layer %r: %r is not key=FORMAT with a key in %s"
                                  % (item, part, ", ".join(LAYER_KEYS)))
            d[key] = fmt.strip()
    return out


def _split_top(s):
    """Split on ';' and on ',' outside <...> and {...}."""
    parts, depth, cur = [], 0, ""
    for ch in s:
        if ch in "<{":
            depth += 1
        elif ch in ">}":
            depth -= 1
        if ch in ";," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return [p for p in (x.strip() for x in parts) if p]


class Options:
    """What build_model needs; the command line fills it, and so can a caller.

    Formats are spellings (strings or {"bits", "integer", ...} objects)."""

    def __init__(self, name, input_quant=None, weight_quant=None, bias_quant=None,
                 accum_quant="auto", result_quant=None, last_result_quant=None, act_quant=None,
                 table=None, rounding="rnd_conv", no_saturate=False, fold_normalization=False,
                 norm_a=None, norm_b=None, input_names=None, output_names=None, layers=None,
                 activation_semantics="hls4ml", softmax_quant=SOFTMAX_DEFAULT_QUANT,
                 softmax_implementation="stable", softmax_table_size=None,
                 softmax_as_argmax=False):
        self.name = name
        self.input_quant, self.weight_quant, self.bias_quant = input_quant, weight_quant, bias_quant
        self.accum_quant, self.result_quant = accum_quant, result_quant
        self.last_result_quant, self.act_quant = last_result_quant, act_quant
        self.table, self.rounding, self.no_saturate = table, rounding, no_saturate
        self.fold_normalization, self.norm_a, self.norm_b = fold_normalization, norm_a, norm_b
        self.input_names, self.output_names = input_names, output_names
        self.layers = layers or {}  # {layer name: {key: format}}
        # whose tanh/sigmoid arithmetic a quantized source's activations follow when
        # --table is not given: 'hls4ml' (its table) or 'source' (the quantizer's own)
        self.activation_semantics = activation_semantics
        # the softmax ending a classifier: its output format, hls4ml implementation and
        # table size (None: the model format's default, 1024); or an argmax in its place
        self.softmax_quant = softmax_quant
        self.softmax_implementation = softmax_implementation
        self.softmax_table_size = softmax_table_size
        self.softmax_as_argmax = softmax_as_argmax


def build_model(net, opts):
    """Quantize `net` with `opts`; returns (text, stats, warnings)."""
    warnings = net.warnings
    check_name(opts.name, "--name")
    width = check_chain(net.layers, net.source)
    n_layers = len(net.layers)
    dense_names = ["fc%d" % (i + 1) for i in range(n_layers)]
    unknown = sorted(set(opts.layers) - set(dense_names))
    if unknown:
        raise ExportError("--layer names %s: the dense layers are %s"
                          % (", ".join(unknown), ", ".join(dense_names)))

    in_text = opts.input_quant or net.input_fmt
    if opts.input_quant and isinstance(net.input_fmt, list):
        warnings.append("%s: --input-quant replaces the first layer's input quantizer (one "
                        "format per element): the inputs are no longer cast to the source's "
                        "formats" % net.source)
    if in_text is None:
        raise ExportError("%s: the input format is not known: give --input-quant" % net.source)
    g_weight = parse_fmt(opts.weight_quant, "--weight-quant") if opts.weight_quant else None
    g_bias = parse_fmt(opts.bias_quant or opts.weight_quant, "--bias-quant") \
        if (opts.bias_quant or opts.weight_quant) else None
    g_result = parse_fmt(opts.result_quant, "--result-quant") if opts.result_quant else None
    g_last = parse_fmt(opts.last_result_quant, "--last-result-quant") \
        if opts.last_result_quant else g_result
    g_act = parse_fmt(opts.act_quant, "--act-quant") if opts.act_quant else None
    g_accum = _accum(opts.accum_quant, "--accum-quant")
    table = parse_table(opts.table)
    softmax_fields = _softmax_fields(opts)  # checked whether or not there is a softmax
    if opts.activation_semantics not in ("hls4ml", "source", "qkeras"):
        raise ExportError("--activation-semantics: expected hls4ml or source, got %r"
                          % (opts.activation_semantics,))
    source_semantics = opts.activation_semantics in ("source", "qkeras")

    if opts.fold_normalization:
        fold_check_a = opts.norm_a if opts.norm_a is not None else \
            (net.normalization or {}).get("a")
        if fold_check_a is not None:
            a = _numbers(fold_check_a, len(net.layers[0].kernel), "%s: normalization a"
                         % net.source)
            zero = [i for i, v in enumerate(a) if v == 0]
            if zero:
                raise ExportError("%s: normalization a is 0 for inputs %s: folding would drop "
                                  "them" % (net.source, zero))
        fold_normalization(net, opts.norm_a, opts.norm_b)

    n_inputs = len(net.layers[0].kernel)
    input_fmt = parse_quant(in_text, "--input-quant", n_inputs)
    if isinstance(input_fmt, list) and all(f.bits == 0 for f in input_fmt):
        raise ExportError("%s: every input element has 0 bits" % net.source)

    def names_from(raw, override, n, where):
        if override is not None:
            raw = [s.strip() for s in override.split(",")] if isinstance(override, str) \
                else list(override)
            where = where[1]
        else:
            where = where[0]
            if raw is None:
                return None
        if not isinstance(raw, list) or len(raw) != n:
            raise ExportError("%s: expected %d names, got %s"
                              % (where, n, len(raw) if isinstance(raw, list) else raw))
        out = [sanitize_name(r, "%s[%d]" % (where, i), warnings) for i, r in enumerate(raw)]
        for i, s in enumerate(out):
            check_name(s, "%s[%d]" % (where, i))
        check_unique(out, where)
        return out

    input_names = names_from(net.inputs, opts.input_names, n_inputs,
                             ("%s: inputs" % net.source, "--input-names"))
    tail = _tail_of(net, opts)
    out_width = width
    raw_outputs = net.outputs
    if tail is not None and tail[0] == "argmax":
        out_width = 1  # the class index
        if raw_outputs is not None and opts.output_names is None:
            net.notes.append("%s: the output is the class index: the source's %d output "
                             "names (%s) are not written (--output-names gives the index "
                             "one)" % (net.source, len(raw_outputs),
                                       ", ".join(str(n) for n in raw_outputs)))
            raw_outputs = None
    output_names = names_from(raw_outputs, opts.output_names, out_width,
                              ("%s: outputs" % net.source, "--output-names"))

    layers_out, stats, layer_names = [], [], []
    for t, text in getattr(net, "pre", None) or []:
        aname = "input_%s" % t
        k = 2
        while aname in layer_names:
            aname = "input_%s%d" % (t, k)
            k += 1
        alayer = {"type": t, "name": aname}
        if text is not None:
            alayer["quant"] = quant_text(parse_quant(text, "%s: %s before the first dense "
                                                     "layer" % (net.source, t), n_inputs))
        layers_out.append(alayer)
        layer_names.append(aname)
    for li, L in enumerate(net.layers):
        last = li == n_layers - 1
        name = dense_names[li]
        where = "%s (%s)" % (L.where, name)
        over = opts.layers.get(name, {})

        def pick(key, source_text, default, flag):
            many = key in ("result", "act")  # one format per element allowed
            parse = (lambda t, w: parse_quant(t, w, len(L.kernel[0]))) if many else parse_fmt
            if key in over:
                return parse(over[key], "--layer %s:%s" % (name, key))
            if source_text is not None:
                return parse(source_text, "%s %s format" % (where, key))
            if default is None and flag:
                raise ExportError("%s: no %s format: give %s (or --layer %s:%s=FORMAT)"
                                  % (where, key, flag, name, key))
            return default

        weight_fmt = pick("weight", L.weight_fmt, g_weight, "--weight-quant")
        bias_fmt = None
        if L.bias is not None:
            if L.bias_unquantized and opts.bias_quant and "bias" not in over:
                bias_fmt = parse_fmt(opts.bias_quant, "--bias-quant")
            else:
                bias_fmt = pick("bias", L.bias_fmt, g_bias, None) or weight_fmt
            if L.bias_unquantized and "bias" not in over and not opts.bias_quant:
                warnings.append("%s: no bias quantizer: the float biases are kept exactly as "
                                "%s (the source adds them unrounded); give --layer %s:bias=FORMAT "
                                "or --bias-quant to round them" % (where, _text(bias_fmt), name))
        accum = _accum(over["accum"], "--layer %s:accum" % name) if "accum" in over else g_accum
        result_fmt = pick("result", L.result_fmt, g_last if last else g_result, None)
        act = L.act
        act_fmt = pick("act", L.act_fmt, g_act, None)
        if act in ("tanh", "sigmoid", "hard_tanh") and act_fmt is None:
            raise ExportError("%s: activation %s needs --act-quant (or --layer %s:act=FORMAT)"
                              % (where, act, name))
        if act == "linear" and "act" not in over and L.act_fmt is None:
            act_fmt = None  # no activation layer at all

        st = {"name": name, "shape": (len(L.kernel), len(L.kernel[0])), "max_dk": Fraction(0),
              "max_db": Fraction(0), "sat": 0, "zeros_in": 0, "zeros_out": 0, "flushed": 0,
              "n": len(L.kernel) * len(L.kernel[0]), "sat_list": [],
              "lsb_w": Fraction(2) ** -weight_fmt.frac,
              "lsb_b": Fraction(2) ** -bias_fmt.frac if bias_fmt else None}

        def q(v, fmt, what, sym):
            code, sat = quantize(v, fmt, opts.rounding, sym)
            qv = fmt.code_value(code)
            if sat:
                st["sat"] += 1
                if len(st["sat_list"]) < 5:
                    st["sat_list"].append("%s %s -> %s" % (what, float(v), exact_decimal(qv)))
            return qv

        kernel_txt = []
        for i, row in enumerate(L.kernel):
            out_row = []
            for j, v in enumerate(row):
                qv = q(v, weight_fmt, "kernel[%d][%d]" % (i, j), L.weight_symmetric)
                v0 = v if L.float_kernel is None else L.float_kernel[i][j]
                st["max_dk"] = max(st["max_dk"], abs(qv - v0))
                if v0 == 0:
                    st["zeros_in"] += 1
                if qv == 0:
                    st["zeros_out"] += 1
                    if v0 != 0:
                        st["flushed"] += 1
                out_row.append(Num(exact_decimal(qv)))
            kernel_txt.append(out_row)
        bias_txt = None
        if L.bias is not None:
            bias_txt = []
            for j, v in enumerate(L.bias):
                qv = q(v, bias_fmt, "bias[%d]" % j, L.bias_symmetric)
                st["max_db"] = max(st["max_db"], abs(qv - v))
                bias_txt.append(Num(exact_decimal(qv)))
        if st["sat"] and opts.no_saturate:
            raise ExportError("%s: %d values do not fit (weights %s, biases %s); e.g. %s"
                              % (where, st["sat"], weight_fmt.describe(),
                                 bias_fmt.describe() if bias_fmt else "none",
                                 "; ".join(st["sat_list"])))
        st["weight_text"] = _text(weight_fmt)
        st["bias_text"] = _text(bias_fmt) if bias_fmt else "-"
        stats.append(st)

        dense = {"type": "dense", "name": name, "units": len(L.kernel[0]),
                 "weight_quant": weight_fmt.text}
        if bias_txt is not None:
            dense["bias_quant"] = bias_fmt.text
        dense["accum_quant"] = accum
        if result_fmt is not None:
            dense["result_quant"] = quant_text(result_fmt)
        dense["kernel"] = kernel_txt
        if bias_txt is not None:
            dense["bias"] = bias_txt
        else:
            dense["use_bias"] = False
        layers_out.append(dense)
        layer_names.append(name)

        last_fmt = result_fmt
        if L.post is not None:
            for t, text in L.post:
                aname = "%s_%s" % (name, t)
                k = 2
                while aname in layer_names:
                    aname = "%s_%s%d" % (name, t, k)
                    k += 1
                alayer = {"type": t, "name": aname}
                if text is not None:
                    q = parse_quant(text, "%s %s format" % (where, t), len(L.kernel[0]))
                    alayer["quant"] = quant_text(q)
                    last_fmt = q
                layers_out.append(alayer)
                layer_names.append(aname)
        elif act != "linear" or act_fmt is not None:
            aname = "%s_%s" % (name, act)
            alayer = {"type": act, "name": aname}
            if act_fmt is not None:
                alayer["quant"] = quant_text(act_fmt)
                last_fmt = act_fmt
            if act in ("tanh", "sigmoid"):
                if opts.table is not None or L.act_table is None:
                    t = table  # --table wins where given
                elif L.act_exact_semantics and source_semantics:
                    t = None  # the exact function rounded to the layer's format
                else:
                    t = parse_table(L.act_table)
                    if L.act_exact_semantics:
                        warnings.append(
                            "%s: %s: the source computes the exact %s; hls4ml's table is used, "
                            "the bits an hls4ml build computes, which differ from the source's "
                            "own outputs (--activation-semantics source for the source's "
                            "arithmetic)" % (L.where, aname, act))
                if t is not None:
                    alayer["table"] = t
            layers_out.append(alayer)
            layer_names.append(aname)

        if last and isinstance(last_fmt, list) and all(f.bits == 0 for f in last_fmt):
            raise ExportError("%s: every element of the network output has 0 bits" % where)

    if tail is not None:
        kind, where = tail
        tname = "%s_%s" % (dense_names[-1], kind)
        k = 2
        while tname in layer_names:
            tname = "%s_%s%d" % (dense_names[-1], kind, k)
            k += 1
        if isinstance(last_fmt, list) and len({_text(f) for f in last_fmt}) > 1 and \
                kind == "softmax":
            prev = layers_out[-1]["name"]
            how = ("give --layer %s:result=FORMAT, or " % prev) \
                if layers_out[-1]["type"] == "dense" else ""
            raise ExportError("%s: the softmax %s reads %s's output, which has one format per "
                              "element; a softmax takes one format: %suse --softmax-as-argmax "
                              "(an argmax compares the values whatever their formats)"
                              % (where, tname, prev, how))
        tlayer = {"type": kind, "name": tname}
        if kind == "softmax":
            tlayer.update(softmax_fields)
        layers_out.append(tlayer)
        layer_names.append(tname)

    for n in layer_names:
        check_name(n, "layer")
    check_unique(layer_names, "layers")

    inp = {"size": n_inputs, "quant": quant_text(input_fmt)}
    if input_names is not None:
        inp["names"] = input_names
    doc = {"format": MODEL_FORMAT, "name": opts.name, "input": inp, "layers": layers_out}
    if output_names is not None:
        doc["output"] = {"names": output_names}
    return dump_json(doc) + "\n", stats, warnings


def _tail_of(net, opts):
    """(kind, where) of the layer that ends the network, or None; --softmax-as-argmax
    replaces a softmax by an argmax (the same class order: its index is the class)."""
    tail = net.tail
    if tail is None:
        if opts.softmax_as_argmax:
            net.warnings.append("%s: --softmax-as-argmax: the network does not end in a "
                                "softmax; nothing replaced" % net.source)
        return None
    if tail.kind == "softmax" and opts.softmax_as_argmax:
        name = "fc%d" % len(net.layers)
        net.notes.append("%s: the softmax is replaced by the argmax layer %s_argmax "
                         "(--softmax-as-argmax): the output is the class index 0..%d "
                         "(format UQ%d.%d), in the order of the softmax's inputs"
                         % (tail.where, name, len(net.layers[-1].kernel[0]) - 1,
                            *(2 * [_index_bits(len(net.layers[-1].kernel[0]))])))
        return "argmax", tail.where
    return tail.kind, tail.where


def _index_bits(n):
    """Bits of an argmax over n inputs: ceil(log2 n), at least 1."""
    return max((n - 1).bit_length(), 1)


def _softmax_fields(opts):
    """The softmax layer's fields: quant always, the others only where not the default."""
    q = parse_fmt(opts.softmax_quant or SOFTMAX_DEFAULT_QUANT, "--softmax-quant")
    out = {"quant": q.text}
    impl = opts.softmax_implementation or "stable"
    if impl not in SOFTMAX_IMPLEMENTATIONS:
        raise ExportError("--softmax-implementation: expected %s, got %r"
                          % (" or ".join(SOFTMAX_IMPLEMENTATIONS), impl))
    if impl != "stable":
        out["implementation"] = impl
    n = opts.softmax_table_size
    if n is not None:
        if isinstance(n, str):
            try:
                n = int(n.strip())
            except ValueError:
                raise ExportError("--softmax-table-size: %r is not an integer" % n)
        if isinstance(n, bool) or not isinstance(n, int) or n < 2 or n > 65536 or n & (n - 1):
            raise ExportError("--softmax-table-size: %r is not a power of two from 2 to 65536"
                              % (n,))
        if n != SOFTMAX_DEFAULT_TABLE_SIZE:
            out["table_size"] = n
    return out


def _elements(q, n):
    return q if isinstance(q, list) else [q] * n


def reach_bits(net):
    """Per dense layer, the width of its exact (`auto`) accumulator, from each input
    element's own range (0-bit elements contribute 0) and the actual weights; None where
    the input format is not known."""
    from .core import Fmt
    if net.input_fmt is None:
        return [None] * len(net.layers)
    n = len(net.layers[0].kernel)
    cur = _elements(parse_quant(net.input_fmt, "input format", n), n)
    for _, text in getattr(net, "pre", None) or []:
        if text is not None:
            cur = _elements(parse_quant(text, "input format", n), n)
    out = []
    for L in net.layers:
        units = len(L.kernel[0])
        wf = parse_fmt(L.weight_fmt, L.where).frac if L.weight_fmt else None
        if wf is None:
            return out + [None] * (len(net.layers) - len(out))
        live = [f for f in cur if f.bits > 0]
        F = wf + max((f.frac for f in live), default=0)
        if L.bias is not None and L.bias_fmt:
            F = max(F, parse_fmt(L.bias_fmt, L.where).frac)
        ranges = [(f.code_value(f.min_code), f.code_value(f.max_code)) if f.bits > 0 else None
                  for f in cur]
        need = Fraction(0)
        for j in range(units):
            lo = hi = L.bias[j] if L.bias is not None else Fraction(0)
            for i, r in enumerate(ranges):
                if r is None:
                    continue
                w = L.kernel[i][j]
                a, b = w * r[0], w * r[1]
                lo += min(a, b)
                hi += max(a, b)
            need = max(need, -lo, hi + Fraction(2) ** -F)
        e = 0  # the smallest e with 2^e >= need: the integer bits are e + 1
        while Fraction(2) ** e < need:
            e += 1
        while e > -200 and Fraction(2) ** (e - 1) >= need:
            e -= 1
        bits = max(e + 1 + F, 1)
        out.append(bits)
        acc = Fmt("auto", bits, bits - F, True)
        nxt = parse_quant(L.result_fmt, L.where, units) if L.result_fmt else acc
        cur = _elements(nxt, units)
        steps = L.post if L.post is not None else (
            [(L.act, L.act_fmt)] if L.act_fmt is not None else [])
        for _, text in steps:
            if text is not None:
                cur = _elements(parse_quant(text, L.where, units), units)
    return out


def _text(fmt):
    return fmt.text if isinstance(fmt.text, str) else dump_json(fmt.text)


def _accum(text, where):
    if text in (None, "auto"):
        return "auto"
    acc = parse_fmt(text, where)
    if acc.rounding != "trn" or acc.overflow != "wrap":
        raise ExportError("%s: an accumulator is always trn/wrap; %r asks for %s/%s"
                          % (where, text, acc.rounding, acc.overflow))
    return acc.text


def report(stats, warnings, source, out, rounding, err, notes=()):
    for w in warnings:
        print("warning: " + w, file=err)
    for n in notes:
        print("note: " + n, file=err)
    print("%s -> %s (%s)" % (source, out, rounding), file=err)
    print("  %-5s %-8s %-10s %14s %8s %14s %8s %5s %9s %9s %7s"
          % ("layer", "shape", "weights", "max|dw|", "LSB", "max|db|", "LSB", "sat", "zeros_in",
             "zeros_out", "flushed"), file=err)
    tot_sat = tot_n = tot_z = 0
    for st in stats:
        tot_sat += st["sat"]
        tot_n += st["n"]
        tot_z += st["zeros_out"]
        db_lsb = float(st["max_db"] / st["lsb_b"]) if st["lsb_b"] else 0.0
        print("  %-5s %-8s %-10s %14.9f %8.4f %14.9f %8.4f %5d %8.2f%% %8.2f%% %7d"
              % (st["name"], "%dx%d" % st["shape"], st["weight_text"], float(st["max_dk"]),
                 float(st["max_dk"] / st["lsb_w"]), float(st["max_db"]), db_lsb,
                 st["sat"], 100.0 * st["zeros_in"] / st["n"], 100.0 * st["zeros_out"] / st["n"],
                 st["flushed"]), file=err)
        for s in st["sat_list"]:
            print("        saturated: " + s, file=err)
    print("  total: %d weights, %.2f%% zero, %d saturated values" % (
        tot_n, 100.0 * tot_z / tot_n, tot_sat), file=err)
