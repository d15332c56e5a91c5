"""mlp2rtl-export: a trained network (Keras, QKeras, HGQ2, PyTorch, float-weights JSON) to model.json v1."""

import argparse
import os
import sys
import tempfile

from .core import ExportError
from .model import Options, build_model, parse_layer_overrides, report

DESCRIPTION = """\
Quantize a trained network into an mlp2rtl model.json v1.

SOURCE is one of:
  *.keras        a Keras 3 (or 2.13+) archive: Dense, Activation, ReLU, Dropout,
                 QKeras QDense / QActivation, and a softmax ending a classifier
                 (Activation('softmax'), Dense(activation='softmax'), Softmax);
                 or an HGQ2 model (QDense, dense QEinsumDense, QUnaryFunctionLUT
                 relu, Quantizer, a final Keras softmax), written with one format
                 per element (input, results, activations) and its per-weight
                 values exactly
  *.h5           a whole Keras model saved as HDF5 (same layers)
  *.json         the plain-JSON weight dump (layers[k].kernel/bias/activation,
                 inputs/outputs names, normalization.a/.b)
  *.onnx         QONNX (Quant nodes with power-of-two scales, Gemm/MatMul, Add,
                 Relu/Tanh/Sigmoid, a final Softmax or ArgMax on the last axis),
                 as Brevitas' export_qonnx writes it; read without onnx installed
  *.pt, *.pth    PyTorch (needs torch): a TorchScript module (torch.jit.save), a
                 whole module (torch.save(m); its class must be importable), or a
                 state_dict with --module package.module:Class; the forward must
                 be a chain of Linear and ReLU/Tanh/Sigmoid/Hardtanh, optionally
                 ended by a softmax (nn.Softmax, torch.softmax, F.softmax) or
                 torch.argmax on the last axis, and is checked against the
                 exported float network before writing
(From Python: mlp2rtl_export.from_torch(module, ...).)

Weights and biases are rounded to their formats exactly (default: to nearest,
ties to even, saturating); the formats come from the QKeras or HGQ2 quantizers
where the source has them, else from the options below, and --layer overrides both.
Dense layers are named fc1, fc2, ...; the activation after fcN is fcN_<type>.
A softmax that ends the network becomes the layer fcN_softmax of the last dense
layer fcN (hls4ml's fixed-point softmax: --softmax-quant, --softmax-implementation,
--softmax-table-size), or with --softmax-as-argmax the layer fcN_argmax, whose
output is the class index; a softmax anywhere else, or on another axis, is refused.
Anything the model format cannot represent is refused with the layer and the
reason; nothing is written then.

Examples:
  mlp2rtl-export net.keras --name ctrl --input-quant Q12.2 --weight-quant Q14.4 \\
      --result-quant Q18.6 --last-result-quant Q12.2 \\
      --act-quant 'ap_fixed<12,1,AP_RND_CONV,AP_SAT>' --table hls4ml -o ctrl.json
  mlp2rtl-export qkeras_model.h5 --name q --input-quant 'ap_fixed<8,3>' -o q.json
  mlp2rtl-export hgq2_model.keras --name h -o h.json
"""


def parser():
    p = argparse.ArgumentParser(prog="mlp2rtl-export", description=DESCRIPTION,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("source", help="the trained network (.keras, .h5 or float-weights .json)")
    p.add_argument("-o", "--output", required=True, help="model.json to write ('-' for stdout)")
    p.add_argument("--name", required=True, help="model name ([A-Za-z][A-Za-z0-9_]*)")
    p.add_argument("--input-quant",
                   help="format of the input words, e.g. Q12.2 (a leading QKeras "
                        "quantized_bits QActivation gives it otherwise)")
    p.add_argument("--weight-quant", help="format of the weights, e.g. Q14.4 (QDense: the "
                                          "kernel quantizer's)")
    p.add_argument("--bias-quant", help="format of the biases (default: --weight-quant, else "
                                        "the layer's weight format)")
    p.add_argument("--accum-quant", default="auto",
                   help="accumulator of every dense layer (default: auto, the exact one)")
    p.add_argument("--result-quant",
                   help="result format of the hidden dense layers (default: the accumulator's)")
    p.add_argument("--last-result-quant",
                   help="result format of the last dense layer (default: --result-quant)")
    p.add_argument("--act-quant", help="output format of tanh/sigmoid/hard_tanh layers (and "
                                       "relu if given; QActivation: the quantizer's)")
    p.add_argument("--table", default=None,
                   help="tanh/sigmoid table of every tanh/sigmoid layer: 'hls4ml', 'none' "
                        "(exact) or a JSON object such as '{\"size\": 1024, \"range\": 4.0, "
                        "\"quant\": \"Q18.8\"}'; default: none, except for QKeras "
                        "quantized_tanh/sigmoid, see --activation-semantics")
    p.add_argument("--activation-semantics", choices=("hls4ml", "source", "qkeras"),
                   default="hls4ml",
                   help="QKeras quantized_tanh(use_real_tanh)/quantized_sigmoid(use_real_sigmoid) "
                        "without --table: 'hls4ml' (default) uses hls4ml's table, as an hls4ml "
                        "build of the model computes; 'source' the quantizer's own arithmetic "
                        "(the exact function rounded to its format, table none), as QKeras "
                        "computes; 'qkeras' is another name for 'source')")
    p.add_argument("--layer", action="append", metavar="NAME:KEY=FMT[;KEY=FMT]",
                   help="per-layer formats (keys weight, bias, accum, result, act), e.g. "
                        "'fc2:weight=Q10.2;result=Q16.6'; repeatable")
    p.add_argument("--rounding", choices=("rnd_conv", "trn"), default="rnd_conv",
                   help="weight/bias rounding: nearest ties-to-even (default) or toward -inf "
                        "(what hls4ml does to float weights)")
    p.add_argument("--no-saturate", action="store_true",
                   help="refuse values outside the weight/bias range instead of saturating them")
    p.add_argument("--fold-normalization", action="store_true",
                   help="fold x_net = a*x_raw + b into the first layer (a, b from --norm-a/"
                        "--norm-b or the source's normalization.a/.b)")
    p.add_argument("--norm-a", help="comma-separated a_i of x_net = a*x_raw + b")
    p.add_argument("--norm-b", help="comma-separated b_i of x_net = a*x_raw + b")
    p.add_argument("--input-names", help="comma-separated input names (default: the source's)")
    p.add_argument("--output-names", help="comma-separated output names (default: the source's)")
    p.add_argument("--softmax-quant", metavar="FMT", default="ap_fixed<16,6>",
                   help="output format of a softmax that ends the network (default "
                        "ap_fixed<16,6>, hls4ml's default precision)")
    p.add_argument("--softmax-implementation", choices=("stable", "latency"),
                   default="stable",
                   help="hls4ml's softmax implementation: 'stable' (default; subtracts the "
                        "maximum first) or 'latency' (tables indexed by the inputs themselves)")
    p.add_argument("--softmax-table-size", metavar="N", type=int, default=None,
                   help="size of the softmax's exp and inverse tables, a power of two from 2 "
                        "to 65536 (default 1024, written only when another size is given)")
    p.add_argument("--softmax-as-argmax", action="store_true",
                   help="write an argmax layer in place of a softmax that ends the network: "
                        "the output is the class index (the same class order), reported on "
                        "stderr")
    p.add_argument("--module", metavar="PKG.MOD:CLASS",
                   help="for a PyTorch state_dict: the nn.Module class its weights belong to")
    p.add_argument("--module-args", metavar="JSON",
                   help="constructor arguments of --module (a JSON list or object)")
    return p


def read_source(path, args=None):
    low = path.lower()
    if low.endswith((".pt", ".pth", ".ts")):
        from .torch_io import read_torch_file
        return read_torch_file(path, getattr(args, "module", None),
                               getattr(args, "module_args", None))
    if low.endswith(".onnx"):
        from .onnx_io import read_qonnx
        return read_qonnx(path)
    if getattr(args, "module", None):
        raise ExportError("--module is only for PyTorch state_dict files (.pt, .pth)")
    if low.endswith(".json"):
        from .readers import read_float_json
        return read_float_json(path)
    if low.endswith((".keras", ".h5", ".hdf5")):
        from .keras_io import read_keras
        return read_keras(path)
    raise ExportError("%s: unknown kind of file (expected .keras, .h5, .json, .onnx, .pt or .pth)" % path)


def _numbers(text, what):
    if text is None:
        return None
    return [t.strip() for t in text.split(",") if t.strip()]


def options_from(args):
    return Options(
        name=args.name, input_quant=args.input_quant, weight_quant=args.weight_quant,
        bias_quant=args.bias_quant, accum_quant=args.accum_quant, result_quant=args.result_quant,
        last_result_quant=args.last_result_quant, act_quant=args.act_quant, table=args.table,
        rounding=args.rounding, no_saturate=args.no_saturate,
        fold_normalization=args.fold_normalization, norm_a=_numbers(args.norm_a, "a"),
        norm_b=_numbers(args.norm_b, "b"), input_names=args.input_names,
        output_names=args.output_names, layers=parse_layer_overrides(args.layer),
        activation_semantics="source" if args.activation_semantics == "qkeras"
        else args.activation_semantics,
        softmax_quant=args.softmax_quant, softmax_implementation=args.softmax_implementation,
        softmax_table_size=args.softmax_table_size, softmax_as_argmax=args.softmax_as_argmax)


def write_atomic(path, text):
    """Write through a temporary file in the same folder, then rename: never a partial file.
    A path that is there and is no regular file or folder (/dev/null, /dev/stdout, a named
    pipe) is written to as it is: a rename would replace the device or pipe with a file."""
    if os.path.exists(path) and not os.path.isfile(path) and not os.path.isdir(path):
        with open(path, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        return
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".mlp2rtl-export-", dir=d)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        if args.norm_a or args.norm_b:
            if not args.fold_normalization:
                raise ExportError("--norm-a/--norm-b are used only with --fold-normalization")
        try:
            net = read_source(args.source, args)
        except ExportError:
            raise
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as e:
            # a file whose structure is not what Keras writes
            raise ExportError("%s: unexpected content (%s: %s); is this a Keras model saved "
                              "whole, or the JSON weight dump?" % (args.source,
                                                                   type(e).__name__, e))
        text, stats, warnings = build_model(net, options_from(args))
        if args.output == "-":
            sys.stdout.write(text)
        else:
            write_atomic(args.output, text)
    except ExportError as e:
        print("mlp2rtl-export: error: %s" % e, file=sys.stderr)
        return 1
    except OSError as e:
        print("mlp2rtl-export: error: %s: %s" % (args.output, e.strerror or e), file=sys.stderr)
        return 1
    report(stats, warnings, args.source, args.output, args.rounding, sys.stderr,
           getattr(net, "notes", ()))
    return 0
