"""Small PyTorch modules the tests and make_fixtures.py use (importable as
torch_modules:Class for --module)."""

import torch
import torch.nn as nn
import torch.nn.functional as F


class FunctionalRelu(nn.Module):
    """Activations as functional calls in forward."""

    def __init__(self):
        super().__init__()
        self.fc1 = nn.Linear(4, 8)
        self.fc2 = nn.Linear(8, 8)
        self.fc3 = nn.Linear(8, 2)

    def forward(self, x):
        return self.fc3(F.relu(self.fc2(F.relu(self.fc1(x)))))


class ReusedTanh(nn.Module):
    """One activation module used twice."""

    def __init__(self):
        super().__init__()
        self.fc1 = nn.Linear(4, 8)
        self.fc2 = nn.Linear(8, 8)
        self.fc3 = nn.Linear(8, 2)
        self.act = nn.Tanh()

    def forward(self, x):
        return self.fc3(self.act(self.fc2(self.act(self.fc1(x)))))


class WrappedSequential(nn.Module):
    def __init__(self):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(4, 8), nn.ReLU(), nn.Dropout(0.1), nn.Linear(8, 2))

    def forward(self, x):
        return torch.sigmoid(self.net(x))


class Skip(nn.Module):
    def __init__(self):
        super().__init__()
        self.fc1 = nn.Linear(4, 4)
        self.fc2 = nn.Linear(4, 2)

    def forward(self, x):
        return self.fc2(self.fc1(x) + x)


class Classifier(nn.Module):
    """8-16-5 relu, then the class probabilities in one of the ways torch writes them:
    'module' (nn.Softmax(dim=-1)), 'functional' (F.softmax), 'torch' (torch.softmax),
    'method' (x.softmax(dim=1)), 'argmax' (torch.argmax(x, dim=-1)), or refused ones:
    'dim0' (softmax over the batch), 'after' (a Linear after the softmax)."""

    __constants__ = ["how"]  # TorchScript folds the choice below

    def __init__(self, how="module"):
        super().__init__()
        self.how = how
        self.fc1 = nn.Linear(8, 16)
        self.fc2 = nn.Linear(16, 5)
        self.sm = nn.Softmax(dim=-1)
        self.fc3 = nn.Linear(5, 2)

    def forward(self, x):
        z = self.fc2(F.relu(self.fc1(x)))
        if self.how == "module":
            return self.sm(z)
        if self.how == "functional":
            return F.softmax(z, dim=-1)
        if self.how == "torch":
            return torch.softmax(z, -1)
        if self.how == "method":
            return z.softmax(dim=1)
        if self.how == "argmax":
            return torch.argmax(z, dim=-1)
        if self.how == "dim0":
            return F.softmax(z, dim=0)
        return self.fc3(self.sm(z))


def brevitas_po2():
    """A Brevitas MLP with power-of-two (fixed-point) quantizers throughout."""
    import brevitas.nn as qnn
    from brevitas.quant.fixed_point import (Int8ActPerTensorFixedPoint,
                                            Int8WeightPerChannelFixedPoint,
                                            Uint8ActPerTensorFixedPoint)
    from brevitas.quant.scaled_int import Int16Bias
    return nn.Sequential(
        qnn.QuantIdentity(act_quant=Int8ActPerTensorFixedPoint, return_quant_tensor=True),
        qnn.QuantLinear(4, 8, bias=True, weight_quant=Int8WeightPerChannelFixedPoint,
                        bias_quant=Int16Bias, return_quant_tensor=True),
        qnn.QuantReLU(act_quant=Uint8ActPerTensorFixedPoint, return_quant_tensor=True),
        qnn.QuantLinear(8, 2, bias=True, weight_quant=Int8WeightPerChannelFixedPoint,
                        bias_quant=Int16Bias, output_quant=Int8ActPerTensorFixedPoint,
                        return_quant_tensor=False))
