"""Tests of the PyTorch reader with torch itself (skipped where torch is not installed;
tools/test-heavy runs them in a venv with torch).

    python3 -m unittest discover -s tools/mlp2rtl_export/tests -p 'heavy_*.py'
"""

import contextlib
import io
import json
import os
import sys
import tempfile
import unittest
import warnings

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

from mlp2rtl_export import ExportError, from_torch  # noqa: E402
from mlp2rtl_export.cli import main  # noqa: E402

try:
    import torch
    import torch.nn as nn
    import torch.nn.functional as F
except ImportError:  # pragma: no cover
    torch = None

KW = dict(name="t", input_quant="Q12.4", weight_quant="ap_fixed<24,4>", act_quant="Q12.8")


def run_cli(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, err.getvalue()


def _script(m):
    s = getattr(torch.jit, "script", None)
    if s is None:  # torch 2.16
        from torch.jit._script import script as s
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return s(m)


def _trace(m, x):
    t = getattr(torch.jit, "trace", None)
    if t is None:
        from torch.jit._trace import trace as t
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return t(m, x)


if torch is not None:
    from torch_modules import Classifier, FunctionalRelu, ReusedTanh, Skip, WrappedSequential


def kinds(text):
    return [(L["type"], L["name"]) for L in json.loads(text)["layers"]]


def float_eval(text, x):
    """The exported model's dense/activation chain in float64 (weights as written)."""
    h = x.double()
    for L in json.loads(text)["layers"]:
        if L["type"] == "dense":
            h = h @ torch.tensor(L["kernel"], dtype=torch.float64)
            if "bias" in L:
                h = h + torch.tensor(L["bias"], dtype=torch.float64)
        elif L["type"] == "relu":
            h = torch.relu(h)
        elif L["type"] == "tanh":
            h = torch.tanh(h)
        elif L["type"] == "sigmoid":
            h = torch.sigmoid(h)
    return h


def brevitas_against_forward(m):
    """Calibrates Brevitas model m on random batches, exports it and compares `mlp2rtl sim`
    with its forward on 2000 inputs: (differing outputs, outputs, largest difference)."""
    from test_fixtures import differing, sim
    from fractions import Fraction
    m.train()
    for _ in range(10):
        m(torch.randn(64, 4))
    m.eval()
    text = from_torch(m, name="b")
    x = torch.randn(2000, 4) * 2.0
    with torch.no_grad():
        y = m(x).double().tolist()
    got = sim(text, [[Fraction(float(v)) for v in row] for row in x.tolist()],
              quantize_inputs=True)
    return differing(got, [[Fraction(v) for v in row] for row in y])


@unittest.skipIf(torch is None, "needs torch")
class TorchGraphTests(unittest.TestCase):
    def setUp(self):
        torch.manual_seed(1)

    def test_functional_relu_is_read(self):
        m = FunctionalRelu()
        text = from_torch(m, **KW)
        self.assertEqual(kinds(text), [("dense", "fc1"), ("relu", "fc1_relu"), ("dense", "fc2"),
                                       ("relu", "fc2_relu"), ("dense", "fc3")])

    def test_reused_activation_module_is_applied_each_time(self):
        m = ReusedTanh()
        text = from_torch(m, **KW)
        self.assertEqual([t for t, _ in kinds(text)],
                         ["dense", "tanh", "dense", "tanh", "dense"])
        # weights in ap_fixed<24,4> (20 fractional bits): the exported float network
        # follows the module to within the weight rounding
        x = torch.randn(200, 4)
        with torch.no_grad():
            d = (float_eval(text, x) - m(x).double()).abs().max().item()
        self.assertLess(d, 1e-4)

    def test_wrapped_sequential_and_torchscript(self):
        m = WrappedSequential()
        a = from_torch(m, **KW)
        self.assertEqual([t for t, _ in kinds(a)], ["dense", "relu", "dense", "sigmoid"])
        self.assertEqual(from_torch(_script(m), **KW), a)
        self.assertEqual(from_torch(_trace(m.eval(), torch.randn(2, 4)), **KW), a)

    def test_refusals_name_the_node(self):
        with self.assertRaises(ExportError) as cm:
            from_torch(Skip(), **KW)
        self.assertIn("branch or skip connection", str(cm.exception))

        class Scaled(nn.Module):
            def __init__(self):
                super().__init__()
                self.fc1 = nn.Linear(3, 2)

            def forward(self, x):
                return F.leaky_relu(self.fc1(x))
        with self.assertRaises(ExportError) as cm:
            from_torch(Scaled(), **KW)
        self.assertIn("node leaky_relu", str(cm.exception))
        with self.assertRaises(ExportError) as cm:
            from_torch(nn.Sequential(nn.Linear(3, 2), nn.Hardtanh(0.0, 6.0)), **KW)
        self.assertIn("Hardtanh(0.0, 6.0)", str(cm.exception))

    def test_self_check_names_the_first_layer_that_differs(self):
        from mlp2rtl_export.torch_io import _fx_ops, _ops_to_layers, self_check
        m = FunctionalRelu()
        ops, gm = _fx_ops(m, "m")
        layers, stages, _ = _ops_to_layers(ops, "m")
        layers[1].act = "linear"  # as a reader that missed the second F.relu would
        stages = [s for s in stages if not (s[2] == "act" and s[1] == 1)]
        with self.assertRaises(ExportError) as cm:
            self_check(m, layers, stages, gm, "m")
        self.assertIn("self-check failed at layer fc3", str(cm.exception))
        layers, stages, _ = _ops_to_layers(ops, "m")
        layers[0].kernel[0][0] += 1  # a wrong weight
        with self.assertRaises(ExportError) as cm:
            self_check(m, layers, stages, gm, "m")
        self.assertIn("self-check failed at layer fc1 ", str(cm.exception))
        with self.assertRaises(ExportError) as cm:
            self_check(m, layers, stages, None, "m")  # no intermediate values
        self.assertIn("self-check failed: the module's outputs differ", str(cm.exception))

    def test_softmax_and_argmax_end_a_classifier(self):
        want = [("dense", "fc1"), ("relu", "fc1_relu"), ("dense", "fc2")]
        texts = {}
        for how in ("module", "functional", "torch", "method", "argmax"):
            torch.manual_seed(3)  # the same weights for every spelling
            m = Classifier(how)
            text = from_torch(m, **KW)
            tail = ("argmax", "fc2_argmax") if how == "argmax" else ("softmax", "fc2_softmax")
            self.assertEqual(kinds(text), want + [tail], how)
            last = json.loads(text)["layers"][-1]
            self.assertEqual(last, {"type": tail[0], "name": tail[1]} if how == "argmax" else
                             {"type": "softmax", "name": "fc2_softmax",
                              "quant": "ap_fixed<16,6>"})
            # TorchScript (script and trace) reads the same chain
            self.assertEqual(from_torch(_script(m), **KW), text, how)
            self.assertEqual(from_torch(_trace(m.eval(), torch.randn(2, 8)), **KW), text, how)
            texts[how] = text
        self.assertTrue(all(texts[h] == texts["module"]
                            for h in ("functional", "torch", "method")))
        torch.manual_seed(3)
        self.assertEqual(from_torch(Classifier("module"), softmax_as_argmax=True, **KW),
                         texts["argmax"])

    def test_softmax_refusals_name_the_node(self):
        with self.assertRaises(ExportError) as cm:
            from_torch(Classifier("dim0"), **KW)
        self.assertIn("node softmax (softmax): softmax(dim=0) over axis 0", str(cm.exception))
        with self.assertRaises(ExportError) as cm:
            from_torch(Classifier("after"), **KW)
        self.assertIn("node fc3 (module fc3, Linear): comes after the softmax of",
                      str(cm.exception))

    def test_self_check_of_the_softmax_and_argmax(self):
        from mlp2rtl_export.torch_io import _fx_ops, _ops_to_layers, self_check
        for how in ("functional", "argmax"):
            m = Classifier(how)
            ops, gm = _fx_ops(m, "m")
            layers, stages, tail = _ops_to_layers(ops, "m")
            self_check(m, layers, stages, gm, "m", tail=tail)  # passes
            layers[1].kernel[0][0] += 4  # a wrong weight of the logits
            with self.assertRaises(ExportError) as cm:
                self_check(m, layers, stages, gm, "m", tail=tail)
            self.assertIn("self-check failed at layer fc2 ", str(cm.exception))

    def test_files(self):
        m = ReusedTanh()
        want = from_torch(m, **KW)
        args = ["--name", "t", "--input-quant", "Q12.4", "--weight-quant", "ap_fixed<24,4>",
                "--act-quant", "Q12.8", "-o", "-"]
        with tempfile.TemporaryDirectory() as d:
            ts = os.path.join(d, "m_script.pt")
            _script(m).save(ts)
            whole = os.path.join(d, "m_whole.pt")
            torch.save(m, whole)
            sd = os.path.join(d, "m_sd.pt")
            torch.save(m.state_dict(), sd)
            for path, extra in ((ts, []), (whole, []),
                                (sd, ["--module", "torch_modules:ReusedTanh"])):
                out = io.StringIO()
                with contextlib.redirect_stdout(out):
                    rc, err = run_cli([path] + args + extra)
                self.assertEqual(rc, 0, err)
                self.assertEqual(out.getvalue(), want, path)
            rc, err = run_cli([sd] + args)
            self.assertEqual(rc, 1)
            self.assertIn("--module package.module:Class", err)
            self.assertNotIn("Traceback", err)
            rc, err = run_cli([sd] + args + ["--module", "torch_modules:Nope"])
            self.assertEqual(rc, 1)
            self.assertIn("has no Nope", err)
            rc, err = run_cli([sd] + args + ["--module", "torch_modules:WrappedSequential"])
            self.assertEqual(rc, 1)
            self.assertIn("cannot build torch_modules:WrappedSequential", err)


@unittest.skipIf(torch is None, "needs torch")
class TorchScriptFixtureTests(unittest.TestCase):
    """The TorchScript files of tests/fixtures/torch against the module's recorded outputs."""

    def test_fixtures_follow_the_recorded_forward(self):
        from test_fixtures import FIX, load_io
        for name in ("reused_tanh_script", "functional_relu_trace"):
            x, y, _ = load_io(os.path.join("torch", name + ".io.json"))
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                rc, err = run_cli([os.path.join(FIX, "torch", name + ".pt"), "--name", "t",
                                   "--input-quant", "Q16.8", "--weight-quant",
                                   "ap_fixed<32,4>", "--act-quant", "ap_fixed<32,2>", "-o", "-"])
            self.assertEqual(rc, 0, err)
            got = float_eval(out.getvalue(), torch.tensor([[float(v) for v in r] for r in x]))
            want = torch.tensor([[float(v) for v in r] for r in y], dtype=torch.float64)
            d = (got - want).abs().max().item()
            print("\n%s.pt: the exported float network is within %.3g of the recorded "
                  "forward" % (name, d), file=sys.stderr)
            self.assertLess(d, 1e-5)


def _brevitas():
    try:
        import brevitas  # noqa: F401
        import onnxoptimizer  # noqa: F401
        return True
    except ImportError:
        return False


@unittest.skipIf(torch is None or not _brevitas(), "needs brevitas, onnx, onnxoptimizer")
class BrevitasModuleTests(unittest.TestCase):
    def test_brevitas_module_is_bit_exact_with_its_forward(self):
        from test_fixtures import BIN
        from torch_modules import brevitas_po2
        torch.manual_seed(3)
        n, total, worst = brevitas_against_forward(brevitas_po2())
        print("\nBrevitas module: %d/%d outputs differ from its forward (max %g) [%s]"
              % (n, total, worst, BIN), file=sys.stderr)
        self.assertEqual(n, 0)

    def test_float_bias_stays_within_float32_rounding(self):
        # Brevitas' default bias_quant=None: the model keeps the float32 bias exactly and
        # adds exactly; Brevitas adds in float32, so the last layer's outputs may differ
        # in their last float32 bits
        import brevitas.nn as qnn
        from brevitas.quant.fixed_point import (Int8ActPerTensorFixedPoint,
                                                Int8WeightPerChannelFixedPoint,
                                                Uint8ActPerTensorFixedPoint)
        torch.manual_seed(4)
        m = nn.Sequential(
            qnn.QuantIdentity(act_quant=Int8ActPerTensorFixedPoint, return_quant_tensor=True),
            qnn.QuantLinear(4, 8, bias=True, weight_quant=Int8WeightPerChannelFixedPoint,
                            return_quant_tensor=True),
            qnn.QuantReLU(act_quant=Uint8ActPerTensorFixedPoint, return_quant_tensor=True),
            qnn.QuantLinear(8, 2, bias=True, weight_quant=Int8WeightPerChannelFixedPoint))
        n, total, worst = brevitas_against_forward(m)
        print("\nBrevitas, float biases: %d/%d outputs differ from its forward (max %g)"
              % (n, total, worst), file=sys.stderr)
        self.assertLess(worst, 1e-6)

    def test_float_scale_quantizer_is_refused_naming_the_layer(self):
        import brevitas.nn as qnn
        from brevitas.quant.scaled_int import Int8WeightPerTensorFloat
        m = nn.Sequential(nn.Identity(), qnn.QuantLinear(4, 2, bias=False,
                                                         weight_quant=Int8WeightPerTensorFloat))
        with self.assertRaises(ExportError) as cm:
            from_torch(m, name="b", input_quant="Q8.4")
        self.assertIn("layer 1 (QuantLinear) weight_quant", str(cm.exception))
        self.assertIn("Int8WeightPerTensorFixedPoint", str(cm.exception))


if __name__ == "__main__":
    unittest.main()
