#!/usr/bin/env python3
"""Export an upstream float network (float-weights.json) to an mlp2rtl model.json v1.

The input is the plain-JSON dump of a Keras Dense stack found in
../upstream-nets/*/float-weights.json:

    {"inputs": [...names...], "outputs": [...names...],
     "normalization": {"a": [...], "b": [...], ...},      (optional)
     "layers": [{"kernel": [[...units...] x inputs], "bias": [...],
                 "activation": "tanh" | "linear" | ...}, ...]}

Every weight and bias is quantized to its format in exact rational arithmetic:
the float's exact binary value (Fraction(float)) is scaled by 2^frac, rounded
to an integer code (rnd_conv: nearest, ties to even; or trn: toward -inf) and
saturated to the format's range.  Each value is written as the exact decimal
expansion of its dyadic value, so the model file says precisely which code is
meant.  The output is deterministic: rerunning gives byte-identical files.

Standard library only (Python 3.11).
"""

import argparse
import json
import math
import re
import sys
from fractions import Fraction

MODEL_FORMAT = "mlp2rtl.model/1"

# --------------------------------------------------------------------------
# fixed-point formats
# --------------------------------------------------------------------------

ROUNDING_MODES = ("trn", "trn_zero", "rnd", "rnd_zero", "rnd_inf", "rnd_min_inf", "rnd_conv")
OVERFLOW_MODES = ("wrap", "sat", "sat_zero", "sat_sym")


class ExportError(Exception):
    """An input the exporter cannot represent; the message names the place."""


class Fmt:
    """A fixed-point format: bits total, integer bits (incl. sign when signed)."""

    def __init__(self, text, bits, integer, signed, rounding="trn", overflow="wrap"):
        self.text = text  # the spelling to write back into the model file
        self.bits = bits
        self.integer = integer
        self.signed = signed
        self.rounding = rounding
        self.overflow = overflow

    @property
    def frac(self):
        return self.bits - self.integer

    @property
    def min_code(self):
        return -(1 << (self.bits - 1)) if self.signed else 0

    @property
    def max_code(self):
        return (1 << (self.bits - 1)) - 1 if self.signed else (1 << self.bits) - 1

    def code_value(self, code):
        return Fraction(code) / (Fraction(2) ** self.frac)

    def describe(self):
        return "%s (%s%d bits, %d fractional, range [%s, %s])" % (
            self.text, "signed " if self.signed else "unsigned ", self.bits, self.frac,
            exact_decimal(self.code_value(self.min_code)),
            exact_decimal(self.code_value(self.max_code)))


_Q_RE = re.compile(r"^(U?)Q(\d+)\.(-?\d+)$")
_AP_RE = re.compile(r"^(ap_fixed|ap_ufixed|fixed|ufixed)\s*<\s*(\d+)\s*,\s*(-?\d+)\s*"
                    r"((?:,\s*[A-Za-z_0-9]+\s*)*)>$")


def _ap_mode(word, what):
    w = word.strip().upper()
    if w.startswith("AP_"):
        w = w[3:]
    w = w.lower()
    allowed = ROUNDING_MODES if what == "rounding" else OVERFLOW_MODES
    if w not in allowed:
        raise ExportError("unknown %s mode %r (expected one of %s)"
                          % (what, word.strip(), ", ".join(allowed)))
    return w


def parse_fmt(text, where):
    """Parse a format spelling (QM.N, UQM.N, ap_fixed<..>, fixed<..>, JSON object)."""
    try:
        if isinstance(text, str) and text.strip().startswith("{"):
            obj = json.loads(text)
            return _fmt_from_object(obj, text, where)
        if isinstance(text, dict):
            return _fmt_from_object(text, text, where)
        s = text.strip()
        m = _Q_RE.match(s)
        if m:
            f = Fmt(s, int(m.group(2)), int(m.group(3)), m.group(1) != "U")
        else:
            m = _AP_RE.match(s)
            if not m:
                raise ExportError("cannot parse format %r (expected QM.N, UQM.N, "
                                  "ap_fixed<M,N[,RND[,OVF]]>, fixed<...> or an object)" % text)
            kind = m.group(1)
            extra = [p for p in m.group(4).split(",") if p.strip()]
            if len(extra) > 2:
                raise ExportError("format %r: the saturation-bits parameter of ap_fixed "
                                  "is not supported" % text)
            rounding = _ap_mode(extra[0], "rounding") if len(extra) >= 1 else "trn"
            overflow = _ap_mode(extra[1], "overflow") if len(extra) >= 2 else "wrap"
            f = Fmt(s, int(m.group(2)), int(m.group(3)), "ufixed" not in kind, rounding, overflow)
    except ExportError as e:
        raise ExportError("%s: %s" % (where, e))
    if not 1 <= f.bits <= 64:
        raise ExportError("%s: format %r has %d bits; a model file allows 1 to 64"
                          % (where, f.text, f.bits))
    if f.overflow == "sat_sym" and f.signed and f.bits < 2:
        raise ExportError("%s: format %r: sat_sym needs a signed format of at least 2 bits"
                          % (where, f.text))
    return f


def _fmt_from_object(obj, text, where):
    if not isinstance(obj, dict) or "bits" not in obj or "integer" not in obj:
        raise ExportError("format object %r needs \"bits\" and \"integer\"" % (text,))
    unknown = set(obj) - {"bits", "integer", "signed", "rounding", "overflow"}
    if unknown:
        raise ExportError("format object %r has unknown keys %s" % (text, sorted(unknown)))
    rounding = obj.get("rounding", "trn")
    overflow = obj.get("overflow", "wrap")
    if rounding not in ROUNDING_MODES:
        raise ExportError("unknown rounding mode %r" % rounding)
    if overflow not in OVERFLOW_MODES:
        raise ExportError("unknown overflow mode %r" % overflow)
    f = Fmt(dict(obj), int(obj["bits"]), int(obj["integer"]), bool(obj.get("signed", True)),
            rounding, overflow)
    return f


# --------------------------------------------------------------------------
# exact numbers
# --------------------------------------------------------------------------

def exact_decimal(q):
    """Exact decimal text of a dyadic rational: '0.0', '-0.5', '3.0', '0.001953125'."""
    q = Fraction(q)
    den = q.denominator
    k = den.bit_length() - 1
    if den != 1 << k:
        raise ValueError("not a dyadic rational: %r" % q)
    neg = q < 0
    num = abs(q.numerator) * 5 ** k  # value = num / 10^k
    digits = str(num)
    if k == 0:
        ip, fp = digits, "0"
    else:
        digits = digits.rjust(k + 1, "0")
        ip, fp = digits[:-k], digits[-k:].rstrip("0") or "0"
    if neg and (ip != "0" or fp != "0"):
        return "-" + ip + "." + fp
    return ip + "." + fp


def to_fraction(v, where):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ExportError("%s: %r is not a number" % (where, v))
    if isinstance(v, float) and (math.isnan(v) or math.isinf(v)):
        raise ExportError("%s: value %r is not finite" % (where, v))
    return Fraction(v)  # exact binary value of the double


def quantize(value, fmt, rounding):
    """Round an exact rational to fmt's grid; saturate to its range.

    Returns (code, saturated)."""
    scaled = value * (Fraction(2) ** fmt.frac)
    if rounding == "rnd_conv":
        code = round(scaled)  # Fraction.__round__: nearest, ties to even
    elif rounding == "trn":
        code = math.floor(scaled)
    else:
        raise ExportError("unsupported rounding %r (rnd_conv or trn)" % rounding)
    if code > fmt.max_code:
        return fmt.max_code, True
    if code < fmt.min_code:
        return fmt.min_code, True
    return code, False


# --------------------------------------------------------------------------
# names
# --------------------------------------------------------------------------

_KEYWORDS = set("""
always and assign automatic begin buf bufif0 bufif1 case casex casez cell cmos config deassign
default defparam design disable edge else end endcase endconfig endfunction endgenerate endmodule
endprimitive endspecify endtable endtask event for force forever fork function generate genvar
highz0 highz1 if ifnone incdir include initial inout input instance integer join large liblist
library localparam macromodule medium module nand negedge nmos nor noshowcancelled not notif0
notif1 or output parameter pmos posedge primitive pull0 pull1 pulldown pullup pulsestyle_onevent
pulsestyle_ondetect rcmos real realtime reg release repeat rnmos rpmos rtran rtranif0 rtranif1
scalared showcancelled signed small specify specparam strong0 strong1 supply0 supply1 table task
time tran tranif0 tranif1 tri tri0 tri1 triand trior trireg unsigned use uwire vectored wait wand
weak0 weak1 while wire wor xnor xor
accept_on alias always_comb always_ff always_latch assert assume before bind bins binsof bit break
byte chandle checker class clocking const constraint context continue cover covergroup coverpoint
cross dist do endchecker endclass endclocking endgroup endinterface endpackage endprogram
endproperty endsequence enum eventually expect export extends extern final first_match foreach
forkjoin global iff ignore_bins illegal_bins implements implies import inside int interconnect
interface intersect join_any join_none let local logic longint matches modport nettype new
nexttime null package packed priority program property protected pure rand randc randcase
randsequence ref reject_on restrict return s_always s_eventually s_nexttime s_until s_until_with
sequence shortint shortreal soft solve static string strong struct super sync_accept_on
sync_reject_on tagged this throughout timeprecision timeunit type typedef union unique unique0
until until_with untyped var virtual void wait_order weak wildcard with within
alignas alignof auto bool char constexpr double false float goto inline long nullptr register
short sizeof static_assert switch thread_local true typeof typeof_unqual volatile
and_eq asm bitand bitor catch char8_t char16_t char32_t compl concept consteval constinit
const_cast co_await co_return co_yield decltype delete dynamic_cast explicit friend mutable
namespace noexcept not_eq operator or_eq private public reinterpret_cast requires static_cast
template throw try typeid typename using wchar_t xor_eq
""".split())

_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def sanitize_name(raw, where, warnings):
    """Map an upstream name to [A-Za-z][A-Za-z0-9_]*, not a keyword, <= 64 chars."""
    s = re.sub(r"[^A-Za-z0-9_]", "_", str(raw))
    if not s or not s[0].isalpha() or not s[0].isascii():
        s = "n_" + s
    if s.lower() in _KEYWORDS:
        s = s + "_v"
    if len(s) > 64:
        s = s[:64]
    if s != raw:
        warnings.append("%s: name %r written as %r" % (where, raw, s))
    return s


def check_name(name, where):
    if not isinstance(name, str) or not _NAME_RE.match(name) or len(name) > 64:
        raise ExportError("%s: name %r is not [A-Za-z][A-Za-z0-9_]* of at most 64 characters"
                          % (where, name))
    if name.lower() in _KEYWORDS:
        raise ExportError("%s: name %r is a Verilog/SystemVerilog/C/C++ keyword" % (where, name))


def check_unique(names, where):
    seen = {}
    for n in names:
        if n.lower() in seen:
            raise ExportError("%s: names %r and %r are the same ignoring case"
                              % (where, seen[n.lower()], n))
        seen[n.lower()] = n


# --------------------------------------------------------------------------
# JSON writer (fixed key order, numbers as exact text, kernel rows on one line)
# --------------------------------------------------------------------------

class Num:
    """A number written verbatim (already exact decimal or integer text)."""

    def __init__(self, text):
        self.text = text


def _scalar(v):
    if isinstance(v, Num):
        return v.text
    if isinstance(v, bool) or v is None:
        return json.dumps(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=True)
    raise TypeError("cannot write %r" % (v,))


def _is_scalar(v):
    return not isinstance(v, (list, dict))


def _flat(v):
    return _is_scalar(v) or (isinstance(v, list) and all(_is_scalar(x) for x in v))


def _inline(v):
    if _is_scalar(v):
        return _scalar(v)
    if isinstance(v, list):
        return "[" + ", ".join(_inline(x) for x in v) + "]"
    return "{" + ", ".join(json.dumps(k) + ": " + _inline(x) for k, x in v.items()) + "}"


def dump_json(v, indent=0, step=2):
    pad = " " * indent
    inner = " " * (indent + step)
    if _flat(v):
        return _inline(v)
    if isinstance(v, dict):
        if all(_flat(x) or (isinstance(x, dict) and all(_flat(y) for y in x.values()))
               for x in v.values()):
            text = _inline(v)
            if len(text) + indent <= 100:
                return text
        items = [inner + json.dumps(k) + ": " + dump_json(x, indent + step, step)
                 for k, x in v.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    items = [inner + dump_json(x, indent + step, step) for x in v]
    return "[\n" + ",\n".join(items) + "\n" + pad + "]"


# --------------------------------------------------------------------------
# export
# --------------------------------------------------------------------------

ACTIVATIONS = ("linear", "tanh", "sigmoid", "relu", "hard_tanh")


def parse_table(text):
    if text is None or text == "none":
        return None
    if text == "hls4ml":
        return "hls4ml"
    try:
        obj = json.loads(text)
    except ValueError:
        raise ExportError("--table: expected 'hls4ml', 'none' or a JSON object such as "
                          "'{\"size\": 1024, \"range\": 4.0, \"quant\": \"Q18.8\"}', got %r" % text)
    if not isinstance(obj, dict) or set(obj) - {"size", "range", "quant"}:
        raise ExportError("--table: object may only have size, range, quant: %r" % text)
    if "size" in obj:
        n = obj["size"]
        if not isinstance(n, int) or n < 2 or n > 65536 or n & (n - 1):
            raise ExportError("--table: size must be a power of two from 2 to 65536")
    if "range" in obj:
        r = Fraction(str(obj["range"]))
        if r <= 0 or (r.numerator & (r.numerator - 1)) or (r.denominator & (r.denominator - 1)):
            raise ExportError("--table: range must be a power of two")
        obj["range"] = Num(exact_decimal(r))
    if "quant" in obj:
        parse_fmt(obj["quant"], "--table quant")
    return obj


def _list_of_numbers(v, n, where):
    if not isinstance(v, list) or len(v) != n:
        raise ExportError("%s: expected a list of %d numbers, got %s"
                          % (where, n, "a list of %d" % len(v) if isinstance(v, list) else type(v).__name__))
    return [to_fraction(x, "%s[%d]" % (where, i)) for i, x in enumerate(v)]


def fold_normalization(src, path, kernel, bias):
    """x_net = a*x_raw + b folded into the first layer:
    kernel'[i][j] = a_i*kernel[i][j]; bias'_j = bias_j + sum_i b_i*kernel[i][j]."""
    norm = src.get("normalization")
    if not isinstance(norm, dict) or "a" not in norm or "b" not in norm:
        raise ExportError("%s: --fold-normalization needs normalization.a and normalization.b "
                          "(x_net = a*x_raw + b); this file has none" % path)
    n_in = len(kernel)
    a = _list_of_numbers(norm["a"], n_in, "%s: normalization.a" % path)
    b = _list_of_numbers(norm["b"], n_in, "%s: normalization.b" % path)
    units = len(bias)
    new_kernel = [[a[i] * kernel[i][j] for j in range(units)] for i in range(n_in)]
    new_bias = [bias[j] + sum((b[i] * kernel[i][j] for i in range(n_in)), Fraction(0))
                for j in range(units)]
    return new_kernel, new_bias


def export(args):
    path = args.source
    try:
        with open(path, "r", encoding="utf-8") as fh:
            src = json.load(fh)
    except OSError as e:
        raise ExportError("%s: cannot read: %s" % (path, e.strerror))
    except ValueError as e:
        raise ExportError("%s: not valid JSON: %s" % (path, e))
    if not isinstance(src, dict) or not isinstance(src.get("layers"), list) or not src["layers"]:
        raise ExportError("%s: expected an object with a non-empty \"layers\" list" % path)

    warnings = []
    model_name = args.name
    check_name(model_name, "--name")

    input_fmt = parse_fmt(args.input_quant, "--input-quant")
    weight_fmt = parse_fmt(args.weight_quant, "--weight-quant")
    bias_fmt = parse_fmt(args.bias_quant or args.weight_quant, "--bias-quant")
    result_fmt = parse_fmt(args.result_quant, "--result-quant") if args.result_quant else None
    last_fmt = parse_fmt(args.last_result_quant, "--last-result-quant") \
        if args.last_result_quant else result_fmt
    act_fmt = parse_fmt(args.act_quant, "--act-quant") if args.act_quant else None
    if args.accum_quant != "auto":
        acc = parse_fmt(args.accum_quant, "--accum-quant")
        if acc.rounding != "trn" or acc.overflow != "wrap":
            raise ExportError("--accum-quant: an accumulator is always trn/wrap; %r asks for %s/%s"
                              % (args.accum_quant, acc.rounding, acc.overflow))
    table = parse_table(args.table)

    # ---- read and check the float layers
    n_layers = len(src["layers"])
    floats = []
    width = None
    for li, layer in enumerate(src["layers"]):
        where = "%s: layers[%d]" % (path, li)
        if not isinstance(layer, dict):
            raise ExportError("%s: not an object" % where)
        kernel = layer.get("kernel")
        if not isinstance(kernel, list) or not kernel or not all(isinstance(r, list) for r in kernel):
            raise ExportError("%s: kernel must be a non-empty list of rows [inputs][units]" % where)
        n_in, units = len(kernel), len(kernel[0])
        if units == 0:
            raise ExportError("%s: kernel has no units" % where)
        if "kernel_shape" in layer and list(layer["kernel_shape"]) != [n_in, units]:
            raise ExportError("%s: kernel_shape %r does not match the kernel [%d][%d]"
                              % (where, layer["kernel_shape"], n_in, units))
        if width is not None and n_in != width:
            raise ExportError("%s: kernel has %d input rows but the previous layer has %d units"
                              % (where, n_in, width))
        width = units
        k = []
        for i, row in enumerate(kernel):
            if len(row) != units:
                raise ExportError("%s: kernel row %d has %d values, row 0 has %d"
                                  % (where, i, len(row), units))
            k.append([to_fraction(v, "%s: kernel[%d][%d]" % (where, i, j))
                      for j, v in enumerate(row)])
        if layer.get("use_bias", True) is False or layer.get("bias") is None:
            b = None
        else:
            b = _list_of_numbers(layer["bias"], units, "%s: bias" % where)
        act = layer.get("activation", "linear")
        if act not in ACTIVATIONS:
            raise ExportError("%s: activation %r is not supported (supported: %s)"
                              % (where, act, ", ".join(ACTIVATIONS)))
        if act in ("tanh", "sigmoid", "hard_tanh") and act_fmt is None:
            raise ExportError("%s: activation %s needs --act-quant" % (where, act))
        floats.append((k, b, act))

    n_inputs = len(floats[0][0])
    if args.fold_normalization:
        k0, b0, a0 = floats[0]
        if b0 is None:
            b0 = [Fraction(0)] * len(k0[0])
        k0, b0 = fold_normalization(src, path, k0, b0)
        floats[0] = (k0, b0, a0)

    # ---- names
    def names_from(key, n, override):
        if override is not None:
            raw = [s.strip() for s in override.split(",")]
            where = "--%s-names" % key[:-1]
        else:
            raw = src.get(key)
            where = "%s: %s" % (path, key)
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

    input_names = names_from("inputs", n_inputs, args.input_names)
    output_names = names_from("outputs", width, args.output_names)

    # ---- quantize
    layers_out = []
    stats = []
    layer_names = []
    for li, (k, b, act) in enumerate(floats):
        last = li == n_layers - 1
        name = "fc%d" % (li + 1)
        where = "%s: layers[%d] (%s)" % (path, li, name)
        units = len(k[0])
        st = {"name": name, "shape": (len(k), units), "max_dk": Fraction(0), "max_db": Fraction(0),
              "sat": 0, "zeros_in": 0, "zeros_out": 0, "flushed": 0, "n": len(k) * units,
              "sat_list": []}

        def q(v, fmt, what):
            code, sat = quantize(v, fmt, args.rounding)
            qv = fmt.code_value(code)
            if sat:
                st["sat"] += 1
                if len(st["sat_list"]) < 5:
                    st["sat_list"].append("%s %s -> %s" % (what, float(v), exact_decimal(qv)))
            return qv

        kernel_txt = []
        for i, row in enumerate(k):
            out_row = []
            for j, v in enumerate(row):
                qv = q(v, weight_fmt, "kernel[%d][%d]" % (i, j))
                st["max_dk"] = max(st["max_dk"], abs(qv - v))
                if v == 0:
                    st["zeros_in"] += 1
                if qv == 0:
                    st["zeros_out"] += 1
                    if v != 0:
                        st["flushed"] += 1
                out_row.append(Num(exact_decimal(qv)))
            kernel_txt.append(out_row)
        bias_txt = None
        if b is not None:
            bias_txt = []
            for j, v in enumerate(b):
                qv = q(v, bias_fmt, "bias[%d]" % j)
                st["max_db"] = max(st["max_db"], abs(qv - v))
                bias_txt.append(Num(exact_decimal(qv)))
        if st["sat"] and args.no_saturate:
            raise ExportError("%s: %d values do not fit (weights %s, biases %s); e.g. %s"
                              % (where, st["sat"], weight_fmt.describe(), bias_fmt.describe(),
                                 "; ".join(st["sat_list"])))
        stats.append(st)

        dense = {"type": "dense", "name": name, "units": units,
                 "weight_quant": weight_fmt.text}
        if bias_txt is not None:
            dense["bias_quant"] = bias_fmt.text
        dense["accum_quant"] = args.accum_quant
        rq = last_fmt if last else result_fmt
        if rq is not None:
            dense["result_quant"] = rq.text
        dense["kernel"] = kernel_txt
        if bias_txt is not None:
            dense["bias"] = bias_txt
        else:
            dense["use_bias"] = False
        layers_out.append(dense)
        layer_names.append(name)

        if act != "linear":
            aname = "%s_%s" % (name, act)
            alayer = {"type": act, "name": aname}
            if act_fmt is not None:
                alayer["quant"] = act_fmt.text
            if act in ("tanh", "sigmoid") and table is not None:
                alayer["table"] = table
            layers_out.append(alayer)
            layer_names.append(aname)

    for n in layer_names:
        check_name(n, "layer")
    check_unique(layer_names, "layers")

    inp = {"size": n_inputs, "quant": input_fmt.text}
    if input_names is not None:
        inp["names"] = input_names
    doc = {"format": MODEL_FORMAT, "name": model_name, "input": inp, "layers": layers_out}
    if output_names is not None:
        doc["output"] = {"names": output_names}
    return dump_json(doc) + "\n", stats, warnings, weight_fmt, bias_fmt


def report(stats, warnings, weight_fmt, bias_fmt, args, out):
    lsb_w = Fraction(2) ** -weight_fmt.frac
    lsb_b = Fraction(2) ** -bias_fmt.frac
    err = sys.stderr
    for w in warnings:
        print("warning: " + w, file=err)
    print("%s -> %s (%s, weights %s, biases %s)" % (args.source, out, args.rounding,
                                                    weight_fmt.text, bias_fmt.text), file=err)
    print("  %-5s %-8s %14s %8s %14s %8s %5s %9s %9s %7s"
          % ("layer", "shape", "max|dw|", "LSB", "max|db|", "LSB", "sat", "zeros_in", "zeros_out",
             "flushed"), file=err)
    tot_sat = 0
    tot_n = 0
    tot_z = 0
    for st in stats:
        tot_sat += st["sat"]
        tot_n += st["n"]
        tot_z += st["zeros_out"]
        print("  %-5s %-8s %14.9f %8.4f %14.9f %8.4f %5d %8.2f%% %8.2f%% %7d"
              % (st["name"], "%dx%d" % st["shape"], float(st["max_dk"]),
                 float(st["max_dk"] / lsb_w), float(st["max_db"]), float(st["max_db"] / lsb_b),
                 st["sat"], 100.0 * st["zeros_in"] / st["n"], 100.0 * st["zeros_out"] / st["n"],
                 st["flushed"]), file=err)
        for s in st["sat_list"]:
            print("        saturated: " + s, file=err)
    print("  total: %d weights, %.2f%% zero, %d saturated values" % (
        tot_n, 100.0 * tot_z / tot_n, tot_sat), file=err)


def main(argv=None):
    p = argparse.ArgumentParser(
        description="Quantize an upstream float-weights.json into an mlp2rtl model.json v1.")
    p.add_argument("source", help="upstream float-weights.json")
    p.add_argument("-o", "--output", required=True, help="model.json to write ('-' for stdout)")
    p.add_argument("--name", required=True, help="model name ([A-Za-z][A-Za-z0-9_]*)")
    p.add_argument("--input-quant", required=True, help="format of the input words, e.g. Q12.2")
    p.add_argument("--weight-quant", required=True, help="format of the weights, e.g. Q14.4")
    p.add_argument("--bias-quant", help="format of the biases (default: --weight-quant)")
    p.add_argument("--accum-quant", default="auto",
                   help="accumulator format for every dense layer (default: auto)")
    p.add_argument("--result-quant",
                   help="result format of the hidden dense layers (default: the accumulator's)")
    p.add_argument("--last-result-quant",
                   help="result format of the last dense layer (default: --result-quant)")
    p.add_argument("--act-quant", help="output format of tanh/sigmoid/hard_tanh layers "
                                       "(relu: default the input's format)")
    p.add_argument("--table", default="none",
                   help="tanh/sigmoid table: 'hls4ml', 'none' (exact; default) or a JSON object")
    p.add_argument("--rounding", choices=("rnd_conv", "trn"), default="rnd_conv",
                   help="weight/bias rounding: nearest ties-to-even (default) or toward -inf")
    p.add_argument("--no-saturate", action="store_true",
                   help="refuse values outside the weight/bias range instead of saturating them")
    p.add_argument("--fold-normalization", action="store_true",
                   help="fold x_net = a*x_raw + b (normalization.a/.b) into the first layer")
    p.add_argument("--input-names", help="comma-separated input names (default: upstream's)")
    p.add_argument("--output-names", help="comma-separated output names (default: upstream's)")
    args = p.parse_args(argv)
    try:
        text, stats, warnings, wf, bf = export(args)
    except ExportError as e:
        print("export_upstream: error: %s" % e, file=sys.stderr)
        return 1
    if args.output == "-":
        sys.stdout.write(text)
    else:
        with open(args.output, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
    report(stats, warnings, wf, bf, args, args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
