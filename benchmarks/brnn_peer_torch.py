#!/usr/bin/python3
"""PyTorch 1.13 peer of benchmarks/ad_brnn_benchmark.cpp (same model, same timed work).

Baxter BRNN: batch 32, 14 inputs, 64 GRU units per direction; an 11-sample window, one
nn.GRU over samples 0..5, another nn.GRU over samples 10..5 (reversed); final states
concatenated (128) -> Linear(128, 7) -> MSELoss; float32, torch.set_num_threads(2).
Timed per batch: zero_grad + forward + backward (no optimizer step), as the C++ benchmark
(Tape::Reset + forward + backward + read/zero gradients). Prints windows/second, and the
single-window (batch 1) no-grad forward time.

    /usr/bin/python3 benchmarks/brnn_peer_torch.py
"""
import sys
import time

import torch

B, N_IN, N_H, STEPS, WINDOW, N_OUT = 32, 14, 64, 6, 11, 7


class Brnn(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.fwd = torch.nn.GRU(N_IN, N_H, batch_first=True)
        self.bwd = torch.nn.GRU(N_IN, N_H, batch_first=True)
        self.dense = torch.nn.Linear(2 * N_H, N_OUT)

    def forward(self, window):
        _, hf = self.fwd(window[:, :STEPS])
        _, hb = self.bwd(torch.flip(window[:, WINDOW - STEPS:], dims=[1]))
        return self.dense(torch.cat([hf[0], hb[0]], dim=1))


def time_loop(fn, min_seconds=3.0):
    for _ in range(50):
        fn()
    n, start, cpu_start = 0, time.perf_counter(), time.process_time()
    while True:
        fn()
        n += 1
        elapsed = time.perf_counter() - start
        if elapsed >= min_seconds and n >= 100:
            return elapsed / n, (time.process_time() - cpu_start) / n


def main():
    # Threads: 2 by default (the comparison setting); an argument overrides it.
    torch.set_num_threads(int(sys.argv[1]) if len(sys.argv) > 1 else 2)
    torch.manual_seed(0)
    model = Brnn()
    loss_fn = torch.nn.MSELoss()
    window = torch.randn(B, WINDOW, N_IN)
    target = torch.randn(B, N_OUT)

    def train_step():
        model.zero_grad()
        loss = loss_fn(model(window), target)
        loss.backward()

    t, cpu = time_loop(train_step)
    print(f"torch {torch.__version__} threads {torch.get_num_threads()}")
    print(f"train step (batch {B}, fwd+bwd, no optimizer): {t * 1e6:.1f} us/batch wall "
          f"({cpu * 1e6:.1f} us CPU of all threads), {B / t:.0f} windows/s")

    one = torch.randn(1, WINDOW, N_IN)

    def infer():
        with torch.no_grad():
            model(one)

    t1, cpu1 = time_loop(infer)
    print(f"inference (batch 1, no_grad): {t1 * 1e6:.1f} us/window wall ({cpu1 * 1e6:.1f} us CPU)")


if __name__ == "__main__":
    main()
