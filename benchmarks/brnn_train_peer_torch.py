#!/usr/bin/python3
"""PyTorch 1.13 peer of BM_BrnnTrainingStep in benchmarks/train_benchmark.cpp.

The same training step of the Baxter NID BRNN: a random prepared trajectory (20,000 samples,
14 inputs, 7 outputs), shuffled windows of 11 samples (5 past + t + 5 future) gathered into a
batch of 32, one nn.GRU(14, 64) over samples 0..5, another over samples 10..5 (reversed),
final states concatenated (128) -> Linear(128, 7) -> MSELoss, backward, torch.optim.Adam step
(lr 1e-3); float32. Prints windows/second for the given thread counts (default 1 and 2).

    /usr/bin/python3 benchmarks/brnn_train_peer_torch.py [threads...]
"""
import sys

import torch

from brnn_peer_torch import Brnn, time_loop  # the forward/backward peer's model and timing

ROWS, N_IN, N_OUT, N_H, PAST, FUTURE, B = 20000, 14, 7, 64, 5, 5, 32
WINDOW = PAST + 1 + FUTURE
import brnn_peer_torch as _fb  # noqa: E402
assert (_fb.WINDOW, _fb.STEPS, _fb.N_IN, _fb.N_H, _fb.N_OUT) == (WINDOW, PAST + 1, N_IN, N_H, N_OUT)


def measure(threads, min_seconds=5.0):
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    X = torch.rand(ROWS, N_IN) * 2 - 1
    Y = torch.rand(ROWS, N_OUT) * 2 - 1
    targets = torch.arange(PAST, ROWS - FUTURE)
    order = targets[torch.randperm(len(targets))]
    offsets = torch.arange(-PAST, FUTURE + 1)
    model = Brnn()
    adam = torch.optim.Adam(model.parameters(), lr=1e-3)
    loss_fn = torch.nn.MSELoss()
    first = 0

    def step():
        nonlocal first
        if first + B > len(order):
            first = 0
        t = order[first:first + B]
        first += B
        window = X[t[:, None] + offsets[None, :]]  # B x WINDOW x N_IN
        adam.zero_grad()
        loss = loss_fn(model(window), Y[t])
        loss.backward()
        adam.step()

    wall, cpu = time_loop(step, min_seconds)  # per batch
    print(f"torch {torch.__version__} threads {threads}: {wall * 1e6:.1f} us/batch wall "
          f"({cpu * 1e6:.1f} us CPU), {B / wall:.0f} windows/s", flush=True)
    return B / wall


def main():
    threads = [int(a) for a in sys.argv[1:]] or [1, 2]
    best = max(measure(t) for t in threads)
    print(f"best windows/s {best:.0f}")


if __name__ == "__main__":
    main()
