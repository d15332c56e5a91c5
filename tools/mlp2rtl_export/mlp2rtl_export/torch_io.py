"""PyTorch modules as a Net, read from the graph they compute.

An `nn.Module` is traced with torch.fx, so its `forward` is read as written:
modules and functional calls (`F.relu`, `torch.tanh`, `x.sigmoid()`), one
module used several times, a Sequential inside a module.  A TorchScript module
(`torch.jit.script` / `torch.jit.trace`, or a file saved with `torch.jit.save`)
is read from its inlined graph.  The graph must be one chain: Linear layers,
each followed by at most one supported activation (dropout, identity and
flatten of a [batch, features] tensor are skipped), and at the end optionally a
softmax (`nn.Softmax`, `torch.softmax`, `F.softmax`, `x.softmax()`) or an argmax
(`torch.argmax`, `x.argmax()`) over the last axis.

Before a Net is returned, the module and the float network read from it are
evaluated on the same random inputs; when they disagree beyond float32
rounding, the export is refused with the first layer whose values differ.
"""

import operator

from .core import ExportError, to_fraction
from .model import Dense, Net, Tail, last_axis

ACT_MODULES = {"Tanh": "tanh", "Sigmoid": "sigmoid", "ReLU": "relu", "Hardtanh": "hard_tanh"}
SKIP_MODULES = ("Dropout", "Identity", "Flatten", "AlphaDropout")
SUPPORTED = ("Linear, ReLU, Tanh, Sigmoid, Hardtanh(-1, 1), Identity, Dropout, Flatten; "
             "Softmax(dim=-1) at the end")


def _torch():
    try:
        import torch
        import torch.fx  # noqa: F401
        import numpy  # noqa: F401  (the self-check)
    except ImportError as e:
        raise ExportError("reading PyTorch modules needs torch and numpy (pip install torch "
                          "numpy): %s" % e)
    return torch


def is_torch_module(obj):
    try:
        import torch
    except ImportError:
        return False
    return isinstance(obj, (torch.nn.Module, torch.jit.ScriptModule))


# --------------------------------------------------------------------------
# the chain of operations
# --------------------------------------------------------------------------

class Op:
    """One step of the chain: ('linear', weight [out][in] tensor, bias or None),
    ('act', activation name), or ('softmax' | 'argmax') ending the chain; `where` names
    it for messages; `key` finds its value in a traced run (fx node name), or None."""

    def __init__(self, kind, where, key=None, weight=None, bias=None, act=None):
        self.kind, self.where, self.key = kind, where, key
        self.weight, self.bias, self.act = weight, bias, act


def _hardtanh_ok(lo, hi, where):
    if float(lo) != -1.0 or float(hi) != 1.0:
        raise ExportError("%s: Hardtanh(%s, %s): only the clamp to [-1, 1] is supported "
                          "(model layer hard_tanh)" % (where, lo, hi))


def _fx_ops(module, source):
    torch = _torch()
    import torch.nn.functional as F
    try:
        gm = torch.fx.symbolic_trace(module)
    except Exception as e:  # tracing runs user code: any error is the module's
        raise ExportError("%s: torch.fx cannot trace the module's forward (%s: %s); write "
                          "forward as a plain chain of Linear and activations without "
                          "data-dependent control flow, or save it with torch.jit.script"
                          % (source, type(e).__name__, str(e).splitlines()[0] if str(e)
                             else ""))
    fn_acts = {torch.relu: "relu", F.relu: "relu", torch.tanh: "tanh", F.tanh: "tanh",
               torch.sigmoid: "sigmoid", F.sigmoid: "sigmoid"}
    fn_skip = (F.dropout, torch.dropout, torch.flatten)
    method_acts = {"relu": "relu", "tanh": "tanh", "sigmoid": "sigmoid", "relu_": "relu",
                   "tanh_": "tanh", "sigmoid_": "sigmoid"}
    ops = []
    cur = None  # the node whose value flows along the chain
    params = {}
    for node in gm.graph.nodes:
        where = "%s: node %s" % (source, node.name)
        if node.op == "placeholder":
            if cur is not None:
                raise ExportError("%s: forward takes more than one input; only one input "
                                  "tensor is supported" % where)
            cur = node
            continue
        if node.op == "get_attr":
            params[node] = _attr(gm, node.target)
            continue
        if node.op == "output":
            out = node.args[0]
            if out is not cur:
                raise ExportError("%s: forward returns %s, not the end of the chain (%s); "
                                  "only a single chain of layers is supported"
                                  % (where, out, cur.name if cur is not None else "-"))
            break
        data = [a for a in node.all_input_nodes if a.op != "get_attr"]
        if data != [cur] or (node.args and node.args[0] is not cur):
            raise ExportError("%s: takes %s, not the output of the step before it (%s): "
                              "only a single chain of Linear and activations is supported"
                              % (where, ", ".join(a.name for a in data) or "no tensor",
                                 cur.name))
        if len(cur.users) != 1:
            raise ExportError("%s: the value %s is used %d times (a branch or skip "
                              "connection): only a single chain is supported"
                              % (where, cur.name, len(cur.users)))
        if node.op == "call_module":
            sub = gm.get_submodule(node.target)
            cls = type(sub).__name__
            where = "%s: node %s (module %s, %s)" % (source, node.name, node.target, cls)
            if node.kwargs or len(node.args) != 1:
                raise ExportError("%s: called with extra arguments" % where)
            if isinstance(sub, torch.nn.Linear):
                ops.append(Op("linear", where, node.name, sub.weight, sub.bias))
            elif cls in ACT_MODULES and type(sub).__module__.startswith("torch.nn"):
                if cls == "Hardtanh":
                    _hardtanh_ok(sub.min_val, sub.max_val, where)
                ops.append(Op("act", where, node.name, act=ACT_MODULES[cls]))
            elif cls == "Softmax" and type(sub).__module__.startswith("torch.nn"):
                if sub.dim is not None:  # None: torch's implicit dim, the last of a matrix
                    last_axis(sub.dim, where, "Softmax(dim=%r)" % (sub.dim,))
                ops.append(Op("softmax", where, node.name))
            elif cls in SKIP_MODULES and type(sub).__module__.startswith("torch.nn"):
                if cls == "Flatten" and (sub.start_dim, sub.end_dim) != (1, -1):
                    raise ExportError("%s: only Flatten(1, -1) is supported" % where)
            elif cls.startswith("Quant") or "brevitas" in type(sub).__module__:
                raise ExportError("%s: Brevitas layers are read from the Brevitas model "
                                  "itself (mlp2rtl_export.from_brevitas), not as a float "
                                  "module" % where)
            else:
                raise ExportError("%s: module %s is not supported (%s)" % (where, cls, SUPPORTED))
        elif node.op == "call_function":
            fn = node.target
            name = getattr(fn, "__name__", str(fn))
            where = "%s: node %s (%s)" % (source, node.name, name)
            if fn is F.linear:
                args = list(node.args) + [None] * 3
                w = node.kwargs.get("weight", args[1])
                b = node.kwargs.get("bias", args[2])
                if w not in params or (b is not None and b not in params):
                    raise ExportError("%s: F.linear's weight and bias must be parameters of "
                                      "the module" % where)
                ops.append(Op("linear", where, node.name, params[w],
                              params[b] if b is not None else None))
            elif fn in fn_acts:
                if len(node.args) != 1 or any(k != "inplace" for k in node.kwargs):
                    raise ExportError("%s: called with extra arguments" % where)
                ops.append(Op("act", where, node.name, act=fn_acts[fn]))
            elif fn is F.hardtanh:
                args = list(node.args[1:]) + [-1.0, 1.0][len(node.args) - 1:]
                lo = node.kwargs.get("min_val", args[0])
                hi = node.kwargs.get("max_val", args[1])
                _hardtanh_ok(lo, hi, where)
                ops.append(Op("act", where, node.name, act="hard_tanh"))
            elif fn in (torch.softmax, F.softmax):
                _softmax_args(node.args[1:], node.kwargs, where)
                ops.append(Op("softmax", where, node.name))
            elif fn is torch.argmax:
                _argmax_args(node.args[1:], node.kwargs, where)
                ops.append(Op("argmax", where, node.name))
            elif fn in fn_skip:
                if fn in (F.dropout, torch.dropout):
                    training = node.kwargs.get("training", node.kwargs.get(
                        "train", node.args[2] if len(node.args) > 2 else True))
                    if training is not False:
                        raise ExportError("%s: dropout in training mode (training=%r)"
                                          % (where, training))
                elif tuple(node.args[1:]) not in ((1,), (1, -1)) or node.kwargs:
                    raise ExportError("%s: only flatten(x, 1) is supported" % where)
            elif fn in (operator.getitem,):
                raise ExportError("%s: indexing is not supported" % where)
            else:
                raise ExportError("%s: function %s is not supported (F.linear, relu, tanh, "
                                  "sigmoid, hardtanh(-1, 1), dropout, flatten; softmax and "
                                  "argmax over dim -1 at the end)" % (where, name))
        elif node.op == "call_method":
            where = "%s: node %s (.%s())" % (source, node.name, node.target)
            if node.target in method_acts and len(node.args) == 1 and not node.kwargs:
                ops.append(Op("act", where, node.name, act=method_acts[node.target]))
            elif node.target == "softmax":
                _softmax_args(node.args[1:], node.kwargs, where)
                ops.append(Op("softmax", where, node.name))
            elif node.target == "argmax":
                _argmax_args(node.args[1:], node.kwargs, where)
                ops.append(Op("argmax", where, node.name))
            else:
                raise ExportError("%s: method .%s() is not supported (.relu(), .tanh(), "
                                  ".sigmoid(); .softmax(-1), .argmax(-1) at the end)"
                                  % (where, node.target))
        else:
            raise ExportError("%s: graph node kind %s is not supported" % (where, node.op))
        cur = node
    return ops, gm


def _softmax_args(args, kwargs, where):
    """softmax(x, dim, dtype=None) over the last axis (F.softmax's _stacklevel ignored)."""
    extra = {k: v for k, v in kwargs.items() if k not in ("dim", "_stacklevel", "dtype")}
    if extra or len(args) > 2:
        raise ExportError("%s: softmax called with arguments other than dim and dtype" % where)
    dim = kwargs.get("dim", args[0] if args else None)
    dtype = kwargs.get("dtype", args[1] if len(args) > 1 else None)
    if dtype is not None:
        raise ExportError("%s: softmax with dtype=%r: only the input's dtype is supported"
                          % (where, dtype))
    if dim is None:
        raise ExportError("%s: softmax without dim: give dim=-1 (the last axis)" % where)
    last_axis(dim, where, "softmax(dim=%r)" % (dim,))


def _argmax_args(args, kwargs, where):
    """argmax(x, dim, keepdim=False) over the last axis."""
    if set(kwargs) - {"dim", "keepdim"} or len(args) > 2:
        raise ExportError("%s: argmax called with arguments other than dim and keepdim" % where)
    dim = kwargs.get("dim", args[0] if args else None)
    if dim is None:
        raise ExportError("%s: argmax without dim is the index into the flattened batch: "
                          "give dim=-1 (the class of each vector)" % where)
    last_axis(dim, where, "argmax(dim=%r)" % (dim,))


def _attr(mod, target):
    obj = mod
    for part in target.split("."):
        obj = getattr(obj, part)
    return obj


def _script_ops(module, source):
    """The chain of a TorchScript module, from its inlined graph."""
    torch = _torch()
    try:
        graph = module.inlined_graph  # a copy: the passes below leave the module alone
        torch._C._jit_pass_constant_propagation(graph)  # F.relu's `if inplace:` and such
        torch._C._jit_pass_dce(graph)
    except Exception as e:
        raise ExportError("%s: cannot read the TorchScript graph (%s)" % (source, e))
    values = {}  # graph value -> ("module", obj) or ("const", x)
    ops = []
    inputs = list(graph.inputs())
    if len(inputs) != 2:
        raise ExportError("%s: the TorchScript forward takes %d inputs; only one tensor is "
                          "supported" % (source, len(inputs) - 1))
    values[inputs[0]] = ("obj", module)
    cur = inputs[1]
    acts = {"aten::relu": "relu", "aten::relu_": "relu", "aten::tanh": "tanh",
            "aten::tanh_": "tanh", "aten::sigmoid": "sigmoid", "aten::sigmoid_": "sigmoid"}
    for node in graph.nodes():
        kind = node.kind()
        outs = list(node.outputs())
        ins = list(node.inputs())
        where = "%s: TorchScript %s" % (source, kind)
        if kind == "prim::GetAttr":
            base = values.get(ins[0])
            if base is None:
                raise ExportError("%s: attribute of an unknown value" % where)
            values[outs[0]] = ("obj", getattr(base[1], node.s("name")))
            continue
        if kind == "prim::Constant":
            values[outs[0]] = ("const", outs[0].toIValue() if hasattr(outs[0], "toIValue")
                               else None)
            continue
        if kind in ("prim::ListConstruct", "prim::TupleConstruct") and cur not in ins:
            values[outs[0]] = ("const", None)
            continue
        if cur not in ins:
            if kind.startswith("prim::") or kind.startswith("aten::"):
                # arithmetic on constants only (no tensor of the chain involved)
                if all(values.get(i, ("?",))[0] == "const" for i in ins):
                    for o in outs:
                        values[o] = ("const", None)
                    continue
            raise ExportError("%s: a step that does not take the chain's value: only a "
                              "single chain of Linear and activations is supported" % where)
        if len([u for u in cur.uses()]) != 1:
            raise ExportError("%s: the chain's value is used more than once (a branch or skip "
                              "connection): only a single chain is supported" % where)
        if kind == "aten::linear":
            w = values.get(ins[1], (None, None))[1]
            b = values.get(ins[2], (None, None))[1]
            if not isinstance(w, torch.Tensor):
                raise ExportError("%s: the weight is not a parameter of the module" % where)
            ops.append(Op("linear", where, None, w, b if isinstance(b, torch.Tensor) else None))
        elif kind in acts:
            ops.append(Op("act", where, None, act=acts[kind]))
        elif kind == "aten::hardtanh":
            lo = values.get(ins[1], (None, -1.0))[1]
            hi = values.get(ins[2], (None, 1.0))[1]
            _hardtanh_ok(lo, hi, where)
            ops.append(Op("act", where, None, act="hard_tanh"))
        elif kind == "aten::softmax":
            dim = values.get(ins[1], (None, None))[1]
            dtype = values.get(ins[2], (None, None))[1] if len(ins) > 2 else None
            if dtype is not None:
                raise ExportError("%s: softmax with dtype=%r: only the input's dtype is "
                                  "supported" % (where, dtype))
            last_axis(dim, where, "softmax(dim=%r)" % (dim,))
            ops.append(Op("softmax", where, None))
        elif kind == "aten::argmax":
            dim = values.get(ins[1], (None, None))[1] if len(ins) > 1 else None
            if dim is None:
                raise ExportError("%s: argmax without dim is the index into the flattened "
                                  "batch: give dim=-1" % where)
            last_axis(dim, where, "argmax(dim=%r)" % (dim,))
            ops.append(Op("argmax", where, None))
        elif kind in ("aten::dropout", "aten::dropout_"):
            if values.get(ins[2], (None, True))[1] is not False:
                raise ExportError("%s: dropout in training mode: call .eval() on the module "
                                  "before tracing or scripting it" % where)
        elif kind == "aten::flatten":
            if (values.get(ins[1], (None, None))[1], values.get(ins[2], (None, None))[1]) \
                    != (1, -1):
                raise ExportError("%s: only flatten(x, 1) is supported" % where)
        else:
            raise ExportError("%s: operation %s is not supported (aten::linear, relu, tanh, "
                              "sigmoid, hardtanh(-1, 1), dropout, flatten; softmax, argmax "
                              "at the end%s)"
                              % (where, kind, "; control flow that depends on the input is "
                                 "not" if kind in ("prim::If", "prim::Loop") else ""))
        cur = outs[0]
    rets = list(graph.outputs())
    if rets != [cur]:
        raise ExportError("%s: the TorchScript forward does not return the end of the chain"
                          % source)
    return ops


# --------------------------------------------------------------------------
# chain -> Net, and the self-check
# --------------------------------------------------------------------------

def _fractions(t, where):
    vals = t.detach().cpu().double().tolist()
    if isinstance(vals, list) and vals and isinstance(vals[0], list):
        return [[to_fraction(v, "%s [%d][%d]" % (where, i, j)) for j, v in enumerate(row)]
                for i, row in enumerate(vals)]
    return [to_fraction(v, "%s [%d]" % (where, j)) for j, v in enumerate(vals)]


def _ops_to_layers(ops, source):
    """The Dense layers, the stages (op, layer index, 'dense'|'act'|'softmax'|'argmax') and
    the Tail (softmax or argmax ending the chain, or None) of a chain of ops."""
    layers, stages = [], []
    tail = None
    for op in ops:
        if tail is not None:
            raise ExportError("%s: comes after the %s of %s: a %s must end the network"
                              % (op.where, tail.kind, tail.where, tail.kind))
        if op.kind in ("softmax", "argmax"):
            if not layers:
                raise ExportError("%s: a %s before the first Linear is not supported"
                                  % (op.where, op.kind))
            tail = Tail(op.kind, op.where)
            stages.append((op, len(layers) - 1, op.kind))
            continue
        if op.kind == "linear":
            w = _fractions(op.weight, op.where + " weight")
            if not w or not isinstance(w[0], list):
                raise ExportError("%s: the weight is not a matrix" % op.where)
            kernel = [[w[j][i] for j in range(len(w))] for i in range(len(w[0]))]
            bias = _fractions(op.bias, op.where + " bias") if op.bias is not None else None
            layers.append(Dense(kernel, bias, "linear", op.where))
            stages.append((op, len(layers) - 1, "dense"))
        else:
            if not layers:
                raise ExportError("%s: an activation before the first Linear is not supported"
                                  % op.where)
            if layers[-1].act != "linear":
                raise ExportError("%s: two activations in a row (%s after %s) are not supported"
                                  % (op.where, op.act, layers[-1].act))
            layers[-1].act = op.act
            stages.append((op, len(layers) - 1, "act"))
    if not layers:
        raise ExportError("%s: no Linear layer in the module's forward" % source)
    return layers, stages, tail


def _float_act(act, h):
    """Activation `act` of the float64 array h (linear: h itself)."""
    import numpy as np
    if act == "relu":
        return np.maximum(h, 0.0)
    if act == "tanh":
        return np.tanh(h)
    if act == "sigmoid":
        return 1.0 / (1.0 + np.exp(-h))
    if act == "hard_tanh":
        return np.clip(h, -1.0, 1.0)
    return h


def float_tail(kind, h):
    """The softmax over the last axis (float64), or the argmax (the first largest; as
    float64, one per row, in a column), of h; h itself for None."""
    import numpy as np
    if kind == "softmax":
        e = np.exp(h - np.max(h, axis=-1, keepdims=True))
        return e / np.sum(e, axis=-1, keepdims=True)
    if kind == "argmax":
        return np.argmax(h, axis=-1).astype(np.float64)[..., None]
    return h


def _float_forward(layers, x, tail=None):
    """The Net's float network in float64 on inputs x [n][in]; every stage's value."""
    import numpy as np
    out = []
    h = x
    for L in layers:
        k = np.array([[float(v) for v in row] for row in L.kernel])
        h = h @ k
        if L.bias is not None:
            h = h + np.array([float(v) for v in L.bias])
        out.append(h)
        h = _float_act(L.act, h)
        if L.act != "linear":
            out.append(h)
    if tail is not None:
        h = float_tail(tail.kind, h)
        out.append(h)
    return out, h


def self_check(module, layers, stages, gm, source, n=512, seed=0, tail=None):
    """Evaluate the module and the float network read from it on random inputs;
    refuse, naming the first layer whose values differ, when they disagree.  An argmax
    (an index) is compared by the logits it picks: the module's choice must be a largest
    logit of the float network, up to the tolerance (float32 ties)."""
    torch = _torch()
    import numpy as np
    n_in = len(layers[0].kernel)
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(n, n_in, generator=g) * 2.0
    dtype = None
    for p in list(module.parameters()) if hasattr(module, "parameters") else []:
        dtype = p.dtype
        break
    xin = x.to(dtype) if dtype is not None else x
    recorded = {}
    was_training = getattr(module, "training", False)
    try:
        if hasattr(module, "eval"):
            module.eval()
        with torch.no_grad():
            if gm is not None:
                class Rec(torch.fx.Interpreter):
                    def run_node(self, node):
                        r = super().run_node(node)
                        if isinstance(r, torch.Tensor):
                            recorded[node.name] = r.detach().double().cpu().numpy()
                        return r
                gm.eval()
                y = Rec(gm).run(xin)
            else:
                y = module(xin)
    except Exception as e:
        raise ExportError("%s: running the module on inputs of shape [%d, %d] failed (%s: %s)"
                          % (source, n, n_in, type(e).__name__, e))
    finally:
        if was_training and hasattr(module, "train"):
            module.train()
    if not isinstance(y, torch.Tensor):
        raise ExportError("%s: forward returns %s, not one tensor" % (source, type(y).__name__))
    y = y.detach().double().cpu().numpy()
    vals, h = _float_forward(layers, x.double().numpy(), tail)
    if tail is not None and tail.kind == "argmax" and y.ndim == h.ndim - 1:
        y = y[..., None]  # keepdim=False: one index per row
    if y.shape != h.shape:
        raise ExportError("%s: the module's output has shape %s, the network read from it %s"
                          % (source, tuple(y.shape), tuple(h.shape)))
    eps = 1e-3 if dtype in (None, torch.float32, torch.float64) else 2e-2

    def differs(a, b):
        tol = eps * (1.0 + float(np.max(np.abs(b))))
        d = float(np.max(np.abs(a - b)))
        return d > tol, d, tol

    argmax = tail is not None and tail.kind == "argmax"
    if gm is not None:
        for (op, li, kind), v in zip([s for s in stages if s[2] != "argmax"],
                                     vals[:-1] if argmax else vals):
            if op.key in recorded:
                bad, d, tol = differs(recorded[op.key], v)
                if bad:
                    raise ExportError(
                        "%s: self-check failed at layer fc%d%s (%s): the module computes "
                        "values up to %.3g away from the network read from it (tolerance "
                        "%.3g); nothing written" % (source, li + 1, "" if kind == "dense"
                                                    else "_" + (kind if kind == "softmax"
                                                                else layers[li].act),
                                                    op.where, d, tol))
    if argmax:
        logits = vals[-2]
        picked = np.take_along_axis(logits, y.astype(np.int64).clip(0, logits.shape[-1] - 1),
                                    axis=-1)[..., 0]
        d = float(np.max(np.max(logits, axis=-1) - picked))
        tol = eps * (1.0 + float(np.max(np.abs(logits))))
        if d > tol or np.any((y < 0) | (y >= logits.shape[-1])):
            raise ExportError("%s: self-check failed at the argmax (%s): the module picks "
                              "classes whose logits are up to %.3g below the largest of the "
                              "network read from it (tolerance %.3g); nothing written"
                              % (source, tail.where, d, tol))
        return d
    bad, d, tol = differs(y, h)
    if bad:
        raise ExportError("%s: self-check failed: the module's outputs differ from the network "
                          "read from it by up to %.3g (tolerance %.3g); the forward computes "
                          "something the reader did not see; nothing written"
                          % (source, d, tol))
    return d


def _is_brevitas(module):
    return any(type(m).__module__.startswith("brevitas") for m in module.modules()) \
        if hasattr(module, "modules") else False


def _cast_one(c, f):
    """Scaled values c (float64, value * 2^frac) rounded with f's mode and fitted with its
    overflow mode: the codes."""
    import numpy as np
    r = f.rounding
    if r == "rnd_conv":
        c = np.round(c)
    elif r == "trn":
        c = np.floor(c)
    elif r == "trn_zero":
        c = np.trunc(c)
    elif r == "rnd":
        c = np.floor(c + 0.5)
    elif r == "rnd_min_inf":
        c = np.ceil(c - 0.5)
    elif r == "rnd_zero":
        c = np.sign(c) * np.ceil(np.abs(c) - 0.5)
    else:  # rnd_inf
        c = np.sign(c) * np.floor(np.abs(c) + 0.5)
    lo, hi = float(f.min_code), float(f.max_code)
    if f.overflow == "sat_sym" and f.signed:
        lo += 1
    if f.overflow == "wrap":
        span = float(1 << f.bits)
        return np.mod(c - lo, span) + lo
    if f.overflow == "sat_zero":
        return np.where((c < lo) | (c > hi), 0.0, c)
    return np.clip(c, lo, hi)


def _cast(h, text):
    """Values h (float64 array) cast to a format (its rounding and overflow), or to a list
    of formats, one per element (the last axis; a 0-bit format gives 0)."""
    import numpy as np
    from .core import parse_quant
    q = parse_quant(text, "format", h.shape[-1])
    if not isinstance(q, list):
        return np.ldexp(_cast_one(np.ldexp(h, q.frac), q), -q.frac)
    out = np.zeros_like(h)
    for e, f in enumerate(q):
        if f.bits > 0:
            out[..., e] = np.ldexp(_cast_one(np.ldexp(h[..., e], f.frac), f), -f.frac)
    return out


def quantized_forward(net, x):
    """The Net with its source formats (input, dense results, activation outputs; one per
    element where the source gives lists) in float64: equal to the fixed-point arithmetic
    for the small formats of quantized sources (values within float64's 53 bits), up to
    float rounding of tanh/sigmoid.  A softmax ending the network is the float one (as the
    source libraries compute it; the model's fixed-point softmax is forward.evaluate's), an
    argmax the index.  forward.evaluate computes a written model exactly."""
    import numpy as np
    cast = getattr(net, "input_cast", None) or net.input_fmt
    h = _cast(x, cast) if cast else x
    for act, fmt in getattr(net, "pre", None) or []:
        h = _float_act(act, h)
        if fmt:
            h = _cast(h, fmt)
    for L in net.layers:
        h = h @ np.array([[float(v) for v in row] for row in L.kernel])
        if L.bias is not None:
            h = h + np.array([float(v) for v in L.bias])
        if L.result_fmt:
            h = _cast(h, L.result_fmt)
        steps = L.post if L.post is not None else [(L.act, L.act_fmt)]
        for act, fmt in steps:
            h = _float_act(act, h)
            if fmt:
                h = _cast(h, fmt)
    tail = getattr(net, "tail", None)
    return float_tail(tail.kind, h) if tail is not None else h


def _brevitas_fixed_point(module, source):
    """Every enabled weight/activation quantizer scales by a power of two with a zero
    zero point (Brevitas' *FixedPoint quantizers), else a refusal naming the layer."""
    for name, proxy in module.named_modules():
        cls = type(proxy).__name__
        if cls not in ("WeightQuantProxyFromInjector", "ActQuantProxyFromInjector"):
            continue
        if not getattr(proxy, "is_quant_enabled", True):
            continue
        parent, _, kind = name.rpartition(".")
        layer = module.get_submodule(parent) if parent else module
        where = "%s: layer %s (%s) %s" % (source, parent or "-", type(layer).__name__, kind)
        parts = {type(s).__name__ for s in proxy.modules()}
        weight = cls.startswith("Weight")
        use = ("weight_quant=Int8WeightPerTensorFixedPoint or Int8WeightPerChannelFixedPoint"
               if weight else "act_quant=Int8ActPerTensorFixedPoint or "
               "Uint8ActPerTensorFixedPoint")
        if "PowerOfTwoRestrictValue" not in parts:
            raise ExportError("%s: the quantizer's scale is a float, not a power of two, so "
                              "it has no fixed-point format; use %s (brevitas.quant."
                              "fixed_point)" % (where, use))
        if "ZeroZeroPoint" not in parts:
            raise ExportError("%s: the quantizer has a zero point; use %s" % (where, use))


def brevitas_net(module, source):
    """A Brevitas model through Brevitas' own QONNX export, read by onnx_io, then
    checked against the Brevitas forward pass."""
    torch = _torch()
    import os
    import tempfile
    import warnings
    import numpy as np
    from .onnx_io import read_qonnx
    try:
        from brevitas.export import export_qonnx
    except ImportError as e:
        raise ExportError("%s: a Brevitas model is read through brevitas.export.export_qonnx, "
                          "which cannot be imported (%s); pip install onnx onnxoptimizer"
                          % (source, e))
    n_in = None
    for m in module.modules():
        if hasattr(m, "in_features"):
            n_in = int(m.in_features)
            break
    if n_in is None:
        raise ExportError("%s: no QuantLinear/Linear layer in the Brevitas model" % source)
    _brevitas_fixed_point(module, source)
    was_training = module.training
    module.eval()
    try:
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "model.onnx")
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    export_qonnx(module, torch.zeros(1, n_in), export_path=path)
            except Exception as e:
                raise ExportError("%s: Brevitas' export_qonnx failed (%s: %s)"
                                  % (source, type(e).__name__, str(e).splitlines()[0]
                                     if str(e) else ""))
            try:
                net = read_qonnx(path)
            except ExportError as e:
                raise ExportError(str(e).replace(path, source + " (as exported to QONNX)"))
        net.source = source
        for L in net.layers:
            L.where = L.where.replace(path, source)
        g = torch.Generator().manual_seed(0)
        x = torch.randn(512, n_in, generator=g) * 2.0
        with torch.no_grad():
            y = module(x)
        y = getattr(y, "value", y).detach().double().numpy()
        h = quantized_forward(net, x.double().numpy())
        if y.ndim == h.ndim - 1:
            y = y[..., None]  # an argmax without keepdim
        d = float(np.max(np.abs(y - h))) if y.shape == h.shape else float("inf")
        tol = 1e-3 * (1.0 + float(np.max(np.abs(y))))
        if y.shape != h.shape or d > tol:
            raise ExportError("%s: self-check failed: the Brevitas forward differs from the "
                              "network read from its QONNX export by up to %.3g; nothing "
                              "written" % (source, d))
    finally:
        if was_training:
            module.train()
    return net


def torch_module_net(module, source="torch module"):
    torch = _torch()
    if _is_brevitas(module):
        return brevitas_net(module, source)
    was_training = getattr(module, "training", False)
    try:
        if hasattr(module, "eval"):
            module.eval()  # dropout traced as the identity
        if isinstance(module, torch.jit.ScriptModule):
            ops, gm = _script_ops(module, source), None
        else:
            ops, gm = _fx_ops(module, source)
    finally:
        if was_training:
            module.train()
    layers, stages, tail = _ops_to_layers(ops, source)
    net = Net(source, layers)
    net.tail = tail
    self_check(module, layers, stages, gm, source, tail=tail)
    return net


# --------------------------------------------------------------------------
# files: TorchScript, a whole pickled module, a state_dict + --module
# --------------------------------------------------------------------------

def _load_class(spec):
    import importlib
    mod, sep, cls = spec.partition(":")
    if not sep or not mod or not cls:
        raise ExportError("--module %r: expected package.module:ClassName" % spec)
    try:
        m = importlib.import_module(mod)
    except Exception as e:
        raise ExportError("--module %r: cannot import %s (%s: %s); is it on PYTHONPATH?"
                          % (spec, mod, type(e).__name__, e))
    obj = m
    for part in cls.split("."):
        if not hasattr(obj, part):
            raise ExportError("--module %r: %s has no %s" % (spec, mod, cls))
        obj = getattr(obj, part)
    return obj


def read_torch_file(path, module_spec=None, module_args=None):
    torch = _torch()
    import json
    import zipfile
    try:
        with open(path, "rb"):
            pass
    except OSError as e:
        raise ExportError("%s: cannot read: %s" % (path, e.strerror))
    scripted = False
    if zipfile.is_zipfile(path):
        with zipfile.ZipFile(path) as z:
            scripted = any(n.split("/", 1)[-1].startswith("code/") for n in z.namelist())
    if scripted:
        try:
            import warnings
            load = getattr(torch.jit, "load", None)
            if load is None:  # torch 2.16 keeps TorchScript loading out of torch.jit's names
                from torch.jit._serialization import load
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m = load(path, map_location="cpu")
        except Exception as e:
            raise ExportError("%s: cannot load the TorchScript module (%s)" % (path, e))
        return torch_module_net(m, path)
    try:
        obj = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:
        raise ExportError("%s: torch.load failed (%s: %s); a whole module needs its class "
                          "importable (PYTHONPATH), or save it with torch.jit.script(m).save()"
                          % (path, type(e).__name__, str(e).splitlines()[0] if str(e) else ""))
    if isinstance(obj, torch.nn.Module):
        if module_spec:
            raise ExportError("%s: holds a whole module; --module is for state_dict files"
                              % path)
        return torch_module_net(obj, path)
    if isinstance(obj, dict) and obj and all(isinstance(v, torch.Tensor) for v in obj.values()):
        if not module_spec:
            raise ExportError("%s: a state_dict holds weights but not the forward that uses "
                              "them: give the module class with --module package.module:Class "
                              "(constructed with --module-args, a JSON list or object), or "
                              "save the module with torch.jit.script(m).save(path)" % path)
        cls = _load_class(module_spec)
        try:
            args = json.loads(module_args) if module_args else []
        except ValueError as e:
            raise ExportError("--module-args %r: not JSON (%s); give a list such as '[4, 8]' or "
                              "an object such as '{\"hidden\": 8}'" % (module_args, e))
        try:
            m = cls(**args) if isinstance(args, dict) else cls(*args)
            m.load_state_dict(obj)
        except Exception as e:
            raise ExportError("%s: cannot build %s and load the state_dict into it (%s: %s)"
                              % (path, module_spec, type(e).__name__, e))
        return torch_module_net(m, path)
    raise ExportError("%s: holds a %s, not a module or a state_dict" % (path, type(obj).__name__))
