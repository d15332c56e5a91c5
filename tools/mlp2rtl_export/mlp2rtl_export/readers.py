"""Readers of the plain-JSON weight dump (float-weights.json) and of PyTorch modules."""

import json

from .core import ACTIVATIONS, ExportError, to_fraction
from .model import Dense, Net, Tail, after_tail, last_axis


def read_float_json(path):
    """The plain-JSON dump of a Keras Dense stack:

        {"inputs": [...], "outputs": [...], "normalization": {"a": [...], "b": [...]},
         "layers": [{"kernel": [[...units...] x inputs], "bias": [...],
                     "activation": "tanh" | "linear" | ...}, ...]}

    The last layer's activation may be "softmax" (the network then ends in a softmax).
    """
    try:
        with open(path, "r", encoding="utf-8") as fh:
            src = json.load(fh)
    except OSError as e:
        raise ExportError("%s: cannot read: %s" % (path, e.strerror))
    except ValueError as e:
        raise ExportError("%s: not valid JSON: %s" % (path, e))
    if not isinstance(src, dict) or not isinstance(src.get("layers"), list) or not src["layers"]:
        raise ExportError("%s: expected an object with a non-empty \"layers\" list" % path)
    layers = []
    tail = None
    for li, layer in enumerate(src["layers"]):
        where = "%s: layers[%d]" % (path, li)
        if not isinstance(layer, dict):
            raise ExportError("%s: not an object" % where)
        kernel = layer.get("kernel")
        if not isinstance(kernel, list) or not kernel or not all(isinstance(r, list) for r in kernel):
            raise ExportError("%s: kernel must be a non-empty list of rows [inputs][units]" % where)
        n_in, units = len(kernel), len(kernel[0])
        if "kernel_shape" in layer and list(layer["kernel_shape"]) != [n_in, units]:
            raise ExportError("%s: kernel_shape %r does not match the kernel [%d][%d]"
                              % (where, layer["kernel_shape"], n_in, units))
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
            bias = layer["bias"]
            if not isinstance(bias, list) or len(bias) != units:
                raise ExportError("%s: bias: expected a list of %d numbers" % (where, units))
            b = [to_fraction(v, "%s: bias[%d]" % (where, j)) for j, v in enumerate(bias)]
        act = layer.get("activation", "linear")
        if act == "softmax":
            if li != len(src["layers"]) - 1:
                raise ExportError("%s: activation 'softmax' on a layer that is not the last: a "
                                  "softmax must end the network" % where)
            tail = Tail("softmax", where)
            act = "linear"
        if act not in ACTIVATIONS:
            raise ExportError("%s: activation %r is not supported (supported: %s)"
                              % (where, act, ", ".join(ACTIVATIONS)))
        layers.append(Dense(k, b, act, where))
    norm = src.get("normalization")
    net = Net(path, layers, src.get("inputs"), src.get("outputs"),
              norm if isinstance(norm, dict) else None)
    net.tail = tail
    return net


# --------------------------------------------------------------------------
# PyTorch
# --------------------------------------------------------------------------

TORCH_ACTS = {"Tanh": "tanh", "Sigmoid": "sigmoid", "ReLU": "relu", "Hardtanh": "hard_tanh",
              "Identity": "linear"}
# a Softmax child (dim -1, or the default) ends the network
TORCH_SKIPPED = ("Dropout", "Flatten")


def torch_net(module, source="torch module"):
    """A Net from an `nn.Sequential` (or any object whose children are Linear and
    activation modules, in order). Linear weights are `[out][in]` (transposed to the
    Keras layout here); Hardtanh must be the default clamp to [-1, 1].

    A real torch module (nn.Module or TorchScript) is read from the graph its
    forward computes and checked against it (torch_io); other objects are read
    from their children in order."""
    from .torch_io import is_torch_module, torch_module_net
    if is_torch_module(module):
        return torch_module_net(module, source)
    children = list(module.children()) if hasattr(module, "children") else list(module)
    if not children:
        raise ExportError("%s: no layers (expected an nn.Sequential of Linear and "
                          "activations)" % source)
    layers = []
    tail = None
    for idx, child in enumerate(children):
        cls = type(child).__name__
        where = "%s: [%d] %s" % (source, idx, cls)
        if cls in TORCH_SKIPPED:
            continue
        after_tail(tail, where)
        if cls == "Softmax":
            if not layers:
                raise ExportError("%s: a softmax before the first Linear is not supported"
                                  % where)
            dim = getattr(child, "dim", None)
            if dim is not None:  # None: torch's implicit choice, the last axis of a matrix
                last_axis(dim, where, "Softmax(dim=%r)" % (dim,))
            tail = Tail("softmax", where)
            continue
        if cls == "Sequential":
            raise ExportError("%s: nested Sequential modules are not supported; flatten them"
                              % where)
        if cls == "Linear":
            w = _tolist(child.weight, where + ".weight")
            if not w or not isinstance(w[0], list):
                raise ExportError("%s: weight is not a matrix" % where)
            kernel = [[to_fraction(float(w[j][i]), "%s weight[%d][%d]" % (where, j, i))
                       for j in range(len(w))] for i in range(len(w[0]))]
            b = getattr(child, "bias", None)
            bias = None
            if b is not None:
                bias = [to_fraction(float(v), "%s bias[%d]" % (where, j))
                        for j, v in enumerate(_tolist(b, where + ".bias"))]
            layers.append(Dense(kernel, bias, "linear", where))
            continue
        if cls in TORCH_ACTS:
            if cls == "Hardtanh" and (float(getattr(child, "min_val", -1.0)) != -1.0
                                      or float(getattr(child, "max_val", 1.0)) != 1.0):
                raise ExportError("%s: Hardtanh(%s, %s): only the clamp to [-1, 1] is supported"
                                  % (where, child.min_val, child.max_val))
            if not layers:
                raise ExportError("%s: an activation before the first Linear is not supported"
                                  % where)
            if layers[-1].act != "linear":
                raise ExportError("%s: two activations in a row are not supported" % where)
            layers[-1].act = TORCH_ACTS[cls]
            continue
        if cls.startswith("Quant"):
            raise ExportError("%s: Brevitas quantized layers are not read; export the float "
                              "nn.Sequential (Linear + activations) with the formats given "
                              "explicitly" % where)
        raise ExportError("%s: module %s is not supported (Linear, Tanh, Sigmoid, ReLU, "
                          "Hardtanh, Identity, Dropout, Flatten; Softmax(dim=-1) at the end)"
                          % (where, cls))
    net = Net(source, layers)
    net.tail = tail
    return net


def _tolist(t, where):
    if hasattr(t, "detach"):
        t = t.detach()
    if hasattr(t, "cpu"):
        t = t.cpu()
    if hasattr(t, "tolist"):
        t = t.tolist()
    if not isinstance(t, list):
        raise ExportError("%s: cannot read the values" % where)
    return t
