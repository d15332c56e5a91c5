"""QONNX `.onnx` files (Quant nodes, as Brevitas' export_qonnx and hls4ml write them) as a Net.

The protobuf is decoded here (standard library only; neither onnx nor qonnx has to be
installed).  The graph must be one chain from its input to its output of

  Quant                       on the chain: the input's format, a dense layer's result
                              format, or an activation's output format; on a weight or
                              bias: the parameter's exact quantized values
  Gemm (alpha = beta = 1, transA = 0), MatMul, Add (a bias)
  Relu, Tanh, Sigmoid         the activation after a dense layer
  Softmax, ArgMax             on the last axis, ending the graph: softmax / argmax
  Identity, Dropout, Flatten  skipped

Quant(x, scale, zero_point, bit_width; signed, narrow, rounding_mode) computes, as
qonnx's execution does, clip(round(x / scale + zero_point), min, max) - zero_point,
times scale, with min/max the signed/unsigned, narrow or not, integer range.  With a
power-of-two scale 2^-f and zero point 0 that is a fixed-point format with f fractional
bits: ap_fixed<b, b-f, AP_RND_CONV, AP_SAT> (signed; AP_SAT_SYM when narrow) or
ap_ufixed<b, b-f, AP_RND_CONV, AP_SAT> (unsigned), for rounding_mode ROUND (half to
even); FLOOR gives AP_TRN.  Weights quantized per output channel get one format holding
every channel's grid exactly.  Anything else (other scales, zero points, operations, a
branch) is refused with the node and what to do.
"""

import struct
from fractions import Fraction

from .core import ExportError
from .model import Dense, Net, Tail, after_tail, last_axis

# --------------------------------------------------------------------------
# protobuf
# --------------------------------------------------------------------------


def _varint(b, i):
    shift = result = 0
    while True:
        c = b[i]
        i += 1
        result |= (c & 0x7F) << shift
        if not c & 0x80:
            return result, i
        shift += 7


def _fields(b):
    """{field number: [values]} of one message (ints for varints, bytes otherwise)."""
    out = {}
    i, n = 0, len(b)
    while i < n:
        key, i = _varint(b, i)
        num, wt = key >> 3, key & 7
        if wt == 0:
            v, i = _varint(b, i)
        elif wt == 1:
            v, i = b[i:i + 8], i + 8
        elif wt == 2:
            ln, i = _varint(b, i)
            v, i = b[i:i + ln], i + ln
        elif wt == 5:
            v, i = b[i:i + 4], i + 4
        else:
            raise ValueError("protobuf wire type %d" % wt)
        out.setdefault(num, []).append(v)
    return out


def _int64(v):
    return v - (1 << 64) if v >= 1 << 63 else v


def _ints(vals):
    out = []
    for v in vals:
        if isinstance(v, int):
            out.append(_int64(v))
        else:  # packed
            i = 0
            while i < len(v):
                x, i = _varint(v, i)
                out.append(_int64(x))
    return out


def _str(vals, default=""):
    return vals[0].decode("utf-8") if vals else default


_DTYPES = {1: ("f", 4), 11: ("d", 8), 6: ("i", 4), 7: ("q", 8), 3: ("b", 1), 2: ("B", 1),
           5: ("h", 2), 4: ("H", 2), 12: ("I", 4), 13: ("Q", 8)}


def _tensor(b):
    """(name, dims, flat list of Python numbers) of a TensorProto."""
    f = _fields(b)
    dims = _ints(f.get(1, []))
    dt = f.get(2, [1])[0]
    name = _str(f.get(8, []))
    if f.get(14, [0])[0] == 1:
        raise ExportError("tensor %s: external data is not supported; save the model with "
                          "its weights inside the file" % name)
    if dt not in _DTYPES:
        raise ExportError("tensor %s: data type %d is not supported" % (name, dt))
    code, size = _DTYPES[dt]
    count = 1
    for d in dims:
        count *= d
    if 9 in f:
        raw = f[9][0]
        vals = list(struct.unpack("<%d%s" % (len(raw) // size, code), raw))
    elif dt == 1 and 4 in f:
        vals = []
        for v in f[4]:
            vals += list(struct.unpack("<%df" % (len(v) // 4), v))
    elif dt == 11 and 10 in f:
        vals = []
        for v in f[10]:
            vals += list(struct.unpack("<%dd" % (len(v) // 8), v))
    elif dt == 7 and 7 in f:
        vals = _ints(f[7])
    elif dt in (6, 3, 2, 5, 4) and 5 in f:
        vals = _ints(f[5])
    else:
        vals = []
    if len(vals) != count:
        raise ExportError("tensor %s: %d values for shape %s" % (name, len(vals), dims))
    return name, dims, vals


def _attr(b):
    f = _fields(b)
    name = _str(f.get(1, []))
    if 2 in f:
        return name, struct.unpack("<f", f[2][0])[0]
    if 3 in f:
        return name, _int64(f[3][0])
    if 4 in f:
        return name, f[4][0].decode("utf-8", "replace")
    if 5 in f:
        return name, _tensor(f[5][0])
    if 8 in f:
        return name, _ints(f[8])
    if 7 in f:
        vals = []
        for v in f[7]:
            vals += list(struct.unpack("<%df" % (len(v) // 4), v))
        return name, vals
    return name, None


class Node:
    def __init__(self, b):
        f = _fields(b)
        self.inputs = [v.decode("utf-8") for v in f.get(1, [])]
        self.outputs = [v.decode("utf-8") for v in f.get(2, [])]
        self.name = _str(f.get(3, []))
        self.op = _str(f.get(4, []))
        self.domain = _str(f.get(7, []))
        self.attrs = dict(_attr(a) for a in f.get(5, []))


def read_graph(path):
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as e:
        raise ExportError("%s: cannot read: %s" % (path, e.strerror))
    try:
        model = _fields(data)
        if 7 not in model:
            raise ValueError("no graph")
        g = _fields(model[7][0])
        nodes = [Node(b) for b in g.get(1, [])]
        inits = {}
        for b in g.get(5, []):
            name, dims, vals = _tensor(b)
            inits[name] = (dims, vals)
        inputs = [_str(_fields(b).get(1, [])) for b in g.get(11, [])]
        outputs = [_str(_fields(b).get(1, [])) for b in g.get(12, [])]
    except ExportError as e:
        raise ExportError("%s: %s" % (path, e))
    except (ValueError, IndexError, struct.error, UnicodeDecodeError) as e:
        raise ExportError("%s: not an ONNX model (%s)" % (path, e))
    return nodes, inits, [i for i in inputs if i not in inits], outputs


# --------------------------------------------------------------------------
# QONNX graph -> Net
# --------------------------------------------------------------------------

def _po2(v):
    """e with v == 2^e, or None."""
    q = Fraction(v)
    if q <= 0:
        return None
    n, d = q.numerator, q.denominator
    if n & (n - 1) or d & (d - 1):
        return None
    return (n.bit_length() - 1) - (d.bit_length() - 1)


def _round_half_even(q):
    return round(q)  # Fraction.__round__: nearest, ties to even


ROUNDINGS = {"ROUND": ("AP_RND_CONV", _round_half_even),
             "FLOOR": ("AP_TRN", lambda q: q.numerator // q.denominator)}


class Quant:
    """A Quant node's constants, checked: exponents of the scales (one, or one per
    output channel), bit width, signedness, narrowness, rounding."""

    def __init__(self, node, consts, where, path):
        self.where = where
        if node.op == "BipolarQuant" or node.op == "Trunc":
            raise ExportError("%s: %s is not supported (Quant only)" % (where, node.op))
        if len(node.inputs) != 4 or any(i not in consts for i in node.inputs[1:]):
            raise ExportError("%s: Quant's scale, zero point and bit width must be "
                              "constants" % where)
        sdims, scale = consts[node.inputs[1]]
        _, zp = consts[node.inputs[2]]
        _, bw = consts[node.inputs[3]]
        if any(z != 0 for z in zp):
            raise ExportError("%s: zero point %s: only zero zero points have a fixed-point "
                              "format; use a symmetric (zero-point-free) quantizer" % (where, zp))
        if len(bw) != 1 or float(bw[0]) != int(bw[0]) or not 1 < int(bw[0]) <= 64:
            raise ExportError("%s: bit width %s: an integer from 2 to 64 is supported"
                              % (where, bw))
        self.bits = int(bw[0])
        self.exps = []
        for s in scale:
            e = _po2(s)
            if e is None:
                raise ExportError("%s: scale %r is not a power of two: only power-of-two "
                                  "scales are exact in fixed point; use a fixed-point "
                                  "quantizer (Brevitas: Int8WeightPerTensorFixedPoint, "
                                  "Int8WeightPerChannelFixedPoint, Int8ActPerTensorFixedPoint, "
                                  "Uint8ActPerTensorFixedPoint)" % (where, s))
            self.exps.append(e)
        self.scale_dims = sdims
        self.signed = int(node.attrs.get("signed", 1)) == 1
        self.narrow = int(node.attrs.get("narrow", 0)) == 1
        self.rounding = str(node.attrs.get("rounding_mode", "ROUND")).upper()
        if self.rounding not in ROUNDINGS:
            raise ExportError("%s: rounding_mode %s is not supported (ROUND, FLOOR)"
                              % (where, self.rounding))
        if self.signed:
            self.lo = -(1 << (self.bits - 1)) + (1 if self.narrow else 0)
            self.hi = (1 << (self.bits - 1)) - 1
        else:
            self.lo = 0
            self.hi = (1 << self.bits) - 1 - (1 if self.narrow else 0)

    def act_format(self):
        if len(self.exps) != 1:
            raise ExportError("%s: a per-channel quantizer of activations has no single "
                              "format; use a per-tensor one" % self.where)
        if not self.signed and self.narrow:
            raise ExportError("%s: an unsigned narrow-range quantizer (largest code 2^b - 2) "
                              "has no fixed-point format" % self.where)
        f = -self.exps[0]
        rnd = ROUNDINGS[self.rounding][0]
        if self.signed:
            return "ap_fixed<%d,%d,%s,%s>" % (self.bits, self.bits - f, rnd,
                                              "AP_SAT_SYM" if self.narrow else "AP_SAT")
        return "ap_ufixed<%d,%d,%s,AP_SAT>" % (self.bits, self.bits - f, rnd)

    def input_format(self):
        """The input words' format: the cast is the identity on values of its grid."""
        return self.act_format().split(",")[0] + "," + self.act_format().split(",")[1] + ">"

    def axis(self, dims):
        """The axis of dims the scales run along (numpy broadcasting), or None."""
        n = len(self.exps)
        if n == 1:
            return None
        sd = list(self.scale_dims)
        if len(sd) > len(dims):
            sd = sd[len(sd) - len(dims):] if all(d == 1 for d in sd[:len(sd) - len(dims)]) \
                else sd
        padded = [1] * (len(dims) - len(sd)) + sd
        axes = [i for i, d in enumerate(padded) if d != 1]
        if len(padded) != len(dims) or len(axes) != 1 or padded[axes[0]] != dims[axes[0]]:
            raise ExportError("%s: scales of shape %s for a tensor of shape %s"
                              % (self.where, self.scale_dims, dims))
        return axes[0]

    def apply(self, dims, vals):
        """The exact quantized values of a constant tensor (row-major, dims)."""
        rnd = ROUNDINGS[self.rounding][1]
        axis = self.axis(dims)
        inner = 1
        if axis is not None:
            for d in dims[axis + 1:]:
                inner *= d
        out = []
        for k, v in enumerate(vals):
            e = self.exps[0] if axis is None else self.exps[(k // inner) % dims[axis]]
            step = Fraction(2) ** e
            code = rnd(Fraction(v) / step)
            code = max(self.lo, min(self.hi, code))
            out.append(code * step)
        return out

    def weight_format(self):
        emin, emax = min(self.exps), max(self.exps)
        # codes in [lo, hi] times 2^e_j: integer bits b + emax (with sign), frac -emin
        width = self.bits + emax - emin
        if width > 64:
            raise ExportError("%s: the per-channel scales range from 2^%d to 2^%d: the "
                              "weights need %d bits, more than 64" % (self.where, emin, emax,
                                                                       width))
        if self.signed:
            return "ap_fixed<%d,%d>" % (width, self.bits + emax)
        return "ap_fixed<%d,%d>" % (width + 1, self.bits + emax + 1)


def read_qonnx(path):
    from .keras_io import exact_format
    nodes, inits, inputs, outputs = read_graph(path)
    if len(inputs) != 1 or len(outputs) != 1:
        raise ExportError("%s: the graph has %d inputs and %d outputs; only one of each is "
                          "supported" % (path, len(inputs), len(outputs)))
    consts = dict(inits)        # name -> (dims, values): initializers, Constant outputs
    params = {}                 # name -> (dims, exact values, format or None): quantized
    users = {}
    for nd in nodes:
        for i in nd.inputs:
            users[i] = users.get(i, 0) + 1
    cur = inputs[0]
    dense = []
    input_fmt = input_cast = None
    pending = None  # "dense": a dense layer's output flows; "act": an activation's
    warnings = []
    tail = None  # a Softmax or ArgMax ending the graph
    for k, nd in enumerate(nodes):
        where = "%s: node %d %s (%s)" % (path, k, nd.name or "-", nd.op)
        if nd.op == "Constant":
            v = nd.attrs.get("value")
            if not isinstance(v, tuple):
                raise ExportError("%s: only tensor constants are supported" % where)
            consts[nd.outputs[0]] = (v[1], v[2])
            continue
        if nd.op in ("Quant", "BipolarQuant", "Trunc") and nd.inputs and nd.inputs[0] in consts:
            q = Quant(nd, consts, where, path)
            dims, vals = consts[nd.inputs[0]]
            params[nd.outputs[0]] = (dims, q.apply(dims, vals), q, q.axis(dims))
            continue
        if nd.op in ("Transpose", "Reshape", "Unsqueeze", "Squeeze", "Identity") and \
                nd.inputs and nd.inputs[0] != cur and \
                (nd.inputs[0] in params or nd.inputs[0] in consts):
            params[nd.outputs[0]] = _reshape_param(nd, params, consts, where)
            continue
        if cur not in nd.inputs:
            raise ExportError("%s: does not take the chain's value %r: only a single chain of "
                              "Quant, Gemm/MatMul, Add and Relu/Tanh/Sigmoid is supported"
                              % (where, cur))
        if users.get(cur, 0) != 1:
            raise ExportError("%s: the value %r is used %d times (a branch or skip "
                              "connection): only a single chain is supported"
                              % (where, cur, users.get(cur, 0)))
        if nd.op not in ("Identity", "Dropout"):
            after_tail(tail, where)
        if nd.op in ("Softmax", "ArgMax"):
            if not dense:
                raise ExportError("%s: a %s before the first Gemm/MatMul is not supported"
                                  % (where, nd.op))
            if nd.op == "Softmax":
                # opset 13 and later: the default axis is -1; before: 1 (the same axis of a
                # [batch, features] tensor)
                last_axis(nd.attrs.get("axis", -1), where, "Softmax")
                tail = Tail("softmax", where)
            else:
                last_axis(nd.attrs.get("axis", 0), where, "ArgMax")
                if int(nd.attrs.get("select_last_index", 0)) != 0:
                    raise ExportError("%s: ArgMax with select_last_index=1: the model's "
                                      "argmax gives the first of equal maxima" % where)
                tail = Tail("argmax", where)
        elif nd.op in ("Quant", "BipolarQuant", "Trunc"):
            q = Quant(nd, consts, where, path)
            fmt = q.act_format()
            if not dense:
                if input_fmt is not None:
                    raise ExportError("%s: two quantizers on the input" % where)
                input_fmt = q.input_format()
                input_cast = fmt
            elif pending == "dense" and dense[-1].result_fmt is None:
                dense[-1].result_fmt = fmt
            elif pending == "act" and dense[-1].act_fmt is None:
                dense[-1].act_fmt = fmt
            else:
                raise ExportError("%s: a second quantizer in a row after %s is not supported"
                                  % (where, dense[-1].where))
        elif nd.op in ("Gemm", "MatMul"):
            if nd.op == "Gemm":
                a = nd.attrs
                if float(a.get("alpha", 1.0)) != 1.0 or float(a.get("beta", 1.0)) != 1.0 or \
                        int(a.get("transA", 0)) != 0:
                    raise ExportError("%s: only alpha = beta = 1 and transA = 0 are supported"
                                      % where)
                trans = int(a.get("transB", 0)) == 1
            else:
                trans = False
            if nd.inputs[0] != cur or len(nd.inputs) < 2:
                raise ExportError("%s: the chain's value must be the first operand" % where)
            dims, w, wq, waxis = _param(nd.inputs[1], params, consts, where)
            if len(dims) != 2:
                raise ExportError("%s: the weight has shape %s, not a matrix" % (where, dims))
            rows, cols = dims
            if trans:  # [out][in]
                kernel = [[w[j * cols + i] for j in range(rows)] for i in range(cols)]
            else:      # [in][out]
                kernel = [[w[i * cols + j] for j in range(cols)] for i in range(rows)]
            D = Dense(kernel, None, "linear", where)
            if wq is not None:
                src_dims, src = _float_source(nd.inputs[1], nodes, params, consts)
                if src is not None and src_dims == dims:
                    D.float_kernel = ([[src[j * cols + i] for j in range(rows)]
                                       for i in range(cols)] if trans else
                                      [[src[i * cols + j] for j in range(cols)]
                                       for i in range(rows)])
                if waxis is not None and waxis != (0 if trans else 1):
                    raise ExportError("%s: weights quantized per input channel have no "
                                      "format per layer; quantize per output channel" % where)
                D.weight_fmt = wq.weight_format()
            else:
                D.weight_fmt = exact_format(
                    [v for row in kernel for v in row], where, "weights")
                warnings.append("%s: the weights are not quantized: their float values are "
                                "kept exactly as %s" % (where, D.weight_fmt))
            if nd.op == "Gemm" and len(nd.inputs) > 2 and nd.inputs[2]:
                _set_bias(D, nd.inputs[2], params, consts, where, warnings)
            dense.append(D)
            pending = "dense"
        elif nd.op == "Add":
            other = [i for i in nd.inputs if i != cur]
            if pending != "dense" or len(other) != 1 or dense[-1].bias is not None:
                raise ExportError("%s: only a bias added to a dense layer's output is "
                                  "supported" % where)
            _set_bias(dense[-1], other[0], params, consts, where, warnings)
        elif nd.op in ("Relu", "Tanh", "Sigmoid"):
            if not dense or pending != "dense":
                raise ExportError("%s: an activation must follow a dense layer (two in a row, "
                                  "or one before the first, are not supported)" % where)
            dense[-1].act = nd.op.lower()
            pending = "act"
        elif nd.op in ("Identity", "Dropout"):
            pass
        elif nd.op == "Flatten" and not dense:
            pass
        else:
            raise ExportError("%s: operation %s is not supported (Quant, Gemm, MatMul, Add, "
                              "Relu, Tanh, Sigmoid, Identity, Dropout; Softmax or ArgMax at "
                              "the end)" % (where, nd.op))
        cur = nd.outputs[0]
    if cur != outputs[0]:
        raise ExportError("%s: the graph's output %r is not the end of the chain (%r)"
                          % (path, outputs[0], cur))
    if not dense:
        raise ExportError("%s: no Gemm/MatMul in the graph" % path)
    net = Net(path, dense, input_fmt=input_fmt)
    net.tail = tail
    net.input_cast = input_cast  # the source's quantizer of float inputs (rnd_conv, sat)
    net.warnings.extend(warnings)
    return net


def _param(name, params, consts, where):
    if name in params:
        return params[name]
    if name in consts:
        dims, vals = consts[name]
        return dims, [Fraction(v) for v in vals], None, None
    raise ExportError("%s: operand %r is neither a constant nor a quantized constant"
                      % (where, name))


def _float_source(name, nodes, params, consts):
    """The float values a quantized weight came from (for the summary), where they are the
    direct input of its Quant node; else (None, None)."""
    for nd in nodes:
        if nd.outputs and nd.outputs[0] == name and nd.op == "Quant" and \
                nd.inputs[0] in consts:
            dims, vals = consts[nd.inputs[0]]
            return dims, [Fraction(v) for v in vals]
    return None, None


def _reshape_param(nd, params, consts, where):
    """Transpose / Reshape / Unsqueeze / Squeeze / Identity of a (quantized) constant, as
    qonnx's GemmToMatMul leaves them on weights and biases."""
    dims, vals, q, axis = _param(nd.inputs[0], params, consts, where)
    if nd.op == "Transpose":
        perm = nd.attrs.get("perm", list(range(len(dims)))[::-1])
        if len(dims) != 2 or list(perm) != [1, 0]:
            if len(dims) == 2 and list(perm) == [0, 1]:
                return dims, vals, q, axis
            raise ExportError("%s: only the transpose of a matrix is supported" % where)
        r, c = dims
        vals = [vals[i * c + j] for j in range(c) for i in range(r)]
        return [c, r], vals, q, None if axis is None else 1 - axis
    if nd.op == "Identity":
        return dims, vals, q, axis
    if nd.op == "Reshape":
        if len(nd.inputs) < 2 or nd.inputs[1] not in consts:
            raise ExportError("%s: the new shape must be a constant" % where)
        new = [int(v) for v in consts[nd.inputs[1]][1]]
        total = len(vals)
        if new.count(-1) == 1:
            known = 1
            for v in new:
                if v != -1:
                    known *= v
            new[new.index(-1)] = total // known
        new = [dims[i] if v == 0 else v for i, v in enumerate(new)]
    else:  # Unsqueeze / Squeeze (axes as attribute or input)
        axes = nd.attrs.get("axes")
        if axes is None and len(nd.inputs) > 1 and nd.inputs[1] in consts:
            axes = [int(v) for v in consts[nd.inputs[1]][1]]
        new = list(dims)
        if nd.op == "Unsqueeze":
            for ax in sorted(a % (len(dims) + len(axes)) for a in axes):
                new.insert(ax, 1)
        else:
            axes = [a % len(dims) for a in axes] if axes else \
                [i for i, d in enumerate(dims) if d == 1]
            new = [d for i, d in enumerate(dims) if i not in axes]
    prod = 1
    for v in new:
        prod *= v
    if prod != len(vals):
        raise ExportError("%s: cannot reshape %s to %s" % (where, dims, new))
    if axis is not None:
        n = dims[axis]
        cand = [i for i, d in enumerate(new) if d == n]
        if len(cand) != 1 or prod != n:
            raise ExportError("%s: a per-channel quantized tensor reshaped from %s to %s"
                              % (where, dims, new))
        axis = cand[0]
    return new, vals, q, axis


def _set_bias(D, name, params, consts, where, warnings):
    from .keras_io import exact_format
    dims, b, bq, _ = _param(name, params, consts, where)
    units = len(D.kernel[0])
    if len(b) != units:
        raise ExportError("%s: the bias has %d values for %d units" % (where, len(b), units))
    D.bias = b
    if bq is not None:
        D.bias_fmt = bq.weight_format()
    else:
        D.bias_fmt = exact_format(b, where, "biases")
        D.bias_unquantized = True
