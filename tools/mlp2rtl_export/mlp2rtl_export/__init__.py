"""mlp2rtl-export: trained networks (Keras, QKeras, PyTorch, Brevitas, QONNX, float-weights JSON)
to model.json v1.

From Python:

    from mlp2rtl_export import from_torch, from_file
    text = from_torch(torch_sequential, name="ctrl", input_quant="Q12.2",
                      weight_quant="Q14.4", result_quant="Q18.6",
                      act_quant="ap_fixed<12,1,AP_RND_CONV,AP_SAT>", table="hls4ml")
    open("ctrl.json", "w").write(text)

The keyword arguments are those of `mlp2rtl_export.model.Options` (the command
line's options; `layers={"fc2": {"result": "Q16.6"}}` for per-layer formats).
Errors raise `ExportError`, whose message names the layer and the reason.
"""

from .core import ExportError
from .model import Options, build_model

__all__ = ["ExportError", "from_torch", "from_file", "Options"]
__version__ = "1.0.0"


def from_torch(module, **options):
    """model.json text of a PyTorch module whose forward is a chain of Linear and
    activations (read from its graph and checked against it), or of a Brevitas model."""
    from .readers import torch_net
    text, _stats, _warnings = build_model(torch_net(module), Options(**options))
    return text


def from_file(path, **options):
    """model.json text of a .keras / .h5 / .onnx / .pt / float-weights .json file."""
    from .cli import read_source
    text, _stats, _warnings = build_model(read_source(path), Options(**options))
    return text
