"""The QKeras round trip with the live libraries (tools/test-heavy runs it in a venv with
qkeras-v3 on Keras 3 / JAX): train briefly, save .keras and .h5, export, and compare
`mlp2rtl sim` with model.predict on 2000 inputs of the input grid.

    python3 -m unittest discover -s tools/mlp2rtl_export/tests -p 'heavy_qkeras.py'
"""

import os
import subprocess
import sys
import tempfile
import unittest
from fractions import Fraction

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)
os.environ.setdefault("KERAS_BACKEND", "jax")

try:
    import qkeras  # noqa: F401
    import numpy as np
except ImportError:  # pragma: no cover
    qkeras = None


@unittest.skipIf(qkeras is None, "needs qkeras (qkeras-v3 on Keras 3)")
class QKerasRoundTrip(unittest.TestCase):
    def test_round_trip_bit_exact(self):
        from make_fixtures import grid_inputs, qkeras_models, train_keras
        from test_fixtures import BIN, differing, export, sim
        import keras
        keras.utils.set_random_seed(5)
        rng = np.random.default_rng(5)
        with tempfile.TemporaryDirectory() as d:
            for name, (m, (ibits, iint)) in qkeras_models(jet=True).items():
                m = train_keras(m, rng, steps=5)
                x = grid_inputs(rng, 2000, m.input_shape[-1], ibits, iint)
                y = m.predict(x, verbose=0).astype(np.float64)
                xs = [[Fraction(float(v)) for v in row] for row in x.tolist()]
                ys = [[Fraction(float(v)) for v in row] for row in y.tolist()]
                for ext in ("keras", "h5"):
                    p = os.path.join(d, "%s.%s" % (name, ext))
                    m.save(p)
                    for sem in ("source", "hls4ml"):
                        text, _ = export(p, "--activation-semantics", sem)
                        n, total, worst = differing(sim(text, xs), ys)
                        print("\n%s.%s, --activation-semantics %s: %d/%d outputs differ from "
                              "model.predict (max %g) [%s]" % (name, ext, sem, n, total, worst,
                                                               BIN), file=sys.stderr)
                        if sem == "source":
                            self.assertEqual(n, 0, "%s.%s" % (name, ext))
                        if name == "jet" and ext == "keras" and sem == "source":
                            # the same model through the hardware: Verilator = reference
                            mp = os.path.join(d, "jet.json")
                            with open(mp, "w") as fh:
                                fh.write(text)
                            o = subprocess.run([BIN, "verify", mp, "--target", "zynq7020",
                                                "--vectors", "2000", "--quiet"],
                                               capture_output=True, text=True)
                            print(o.stdout.strip() or o.stderr.strip(), file=sys.stderr)
                            self.assertEqual(o.returncode, 0, o.stderr)
                            self.assertIn(" 0 mismatches", o.stdout)


if __name__ == "__main__":
    unittest.main()
