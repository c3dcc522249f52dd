#!/usr/bin/python3
"""PyTorch peer of benchmarks/runtime_benchmark.cpp: single-step latency, batch 1.

The same models (shapes, windows, activations) as the C++ benchmark; per step: the new sample
normalised into a sliding window (a tensor), the model's forward pass on that one window under
torch.inference_mode(), the outputs denormalised, as a controller would run PyTorch each tick.
float32, torch.set_num_threads(1) (a control loop's single thread). Prints one line per model:
"<model> <ns per step>".

    /usr/bin/python3 benchmarks/runtime_peer_torch.py
"""
import time

import torch

torch.set_num_threads(1)
torch.manual_seed(0)


class Brnn(torch.nn.Module):
    def __init__(self, n_in, n, n_out, past, future, cell):
        super().__init__()
        rnn = torch.nn.GRU if cell == "gru" else torch.nn.LSTM
        self.fwd = rnn(n_in, n, batch_first=True)
        self.bwd = rnn(n_in, n, batch_first=True)
        self.dense = torch.nn.Linear(2 * n, n_out)
        self.past = past

    def forward(self, w):
        _, hf = self.fwd(w[:, : self.past + 1])
        _, hb = self.bwd(torch.flip(w[:, self.past :], dims=[1]))
        if isinstance(hf, tuple):
            hf, hb = hf[0], hb[0]
        return self.dense(torch.cat([hf[0], hb[0]], dim=1))


class Recurrent(torch.nn.Module):
    """gru: a GRU over samples 0..past; lstm: LSTM over the window, dense head."""

    def __init__(self, n_in, n, n_out, steps, cell, hidden=()):
        super().__init__()
        rnn = torch.nn.GRU if cell == "gru" else torch.nn.LSTM
        self.rnn = rnn(n_in, n, batch_first=True)
        layers, width = [], n
        for h in hidden:
            layers += [torch.nn.Linear(width, h), torch.nn.Tanh()]
            width = h
        layers.append(torch.nn.Linear(width, n_out))
        self.head = torch.nn.Sequential(*layers)
        self.steps = steps

    def forward(self, w):
        out, _ = self.rnn(w[:, : self.steps])
        return self.head(out[:, -1])


def mlp(n_flat, hidden, n_out, act):
    layers, width = [torch.nn.Flatten()], n_flat
    for h in hidden:
        layers += [torch.nn.Linear(width, h), act()]
        width = h
    layers.append(torch.nn.Linear(width, n_out))
    return torch.nn.Sequential(*layers)


class Poly(torch.nn.Module):
    """Second-order polynomial features [x, x_i x_j (i <= j)] then a linear layer."""

    def __init__(self, n, n_out):
        super().__init__()
        self.iu = torch.triu_indices(n, n)
        self.linear = torch.nn.Linear(n + n * (n + 1) // 2, n_out)

    def forward(self, w):
        x = w.flatten(1)
        outer = (x.unsqueeze(2) * x.unsqueeze(1))[:, self.iu[0], self.iu[1]]
        return self.linear(torch.cat([x, outer], dim=1))


def leaky():
    return torch.nn.LeakyReLU(0.01)


# name: (inputs, outputs, window, model)
MODELS = {
    "baxter_brnn": (14, 7, 11, Brnn(14, 64, 7, 5, 5, "gru")),
    "baxter_brnn_lstm": (14, 7, 11, Brnn(14, 64, 7, 5, 5, "lstm")),
    "baxter_gru": (14, 7, 11, Recurrent(14, 64, 7, 6, "gru")),
    "baxter_mlp": (14, 7, 11, mlp(14 * 11, [64, 128, 64], 7, torch.nn.Tanh)),
    "lstm_scheme1": (14, 7, 10, Recurrent(14, 100, 7, 10, "lstm", [25])),
    "hexapod_ols": (6, 3, 4, mlp(24, [], 3, None)),
    "hexapod_poly": (6, 3, 4, Poly(24, 3)),
    "hexapod_relu100": (6, 3, 4, mlp(24, [100], 3, leaky)),
    "joint_module_3_10_1": (3, 1, 1, mlp(3, [10], 1, torch.nn.Tanh)),
}


def step_latency(n_in, n_out, window, model, min_seconds=2.0):
    samples = torch.randn(1024, n_in)
    offset, scale = torch.randn(n_in), torch.rand(n_in) + 0.5
    out_offset, out_scale = torch.randn(n_out), torch.rand(n_out) + 0.5
    w = torch.zeros(1, window, n_in)
    model.eval()
    k = 0

    def step():
        nonlocal k, w
        x = (samples[k % 1024] - offset) / scale
        k += 1
        w = torch.cat([w[:, 1:], x.view(1, 1, n_in)], dim=1)
        return model(w)[0] * out_scale + out_offset

    with torch.inference_mode():
        for _ in range(200):
            step()
        n, start = 0, time.perf_counter()
        while True:
            step()
            n += 1
            elapsed = time.perf_counter() - start
            if elapsed >= min_seconds and n >= 1000:
                return elapsed / n * 1e9


def main():
    print(f"# torch {torch.__version__}, 1 thread, batch 1")
    for name, (n_in, n_out, window, model) in MODELS.items():
        print(f"{name} {step_latency(n_in, n_out, window, model):.1f}", flush=True)


if __name__ == "__main__":
    main()
