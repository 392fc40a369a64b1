"""The FGD autoencoder (GENEA's embedding_net, as stages/nn/src/models/fgd.rs
builds it) trained one step at a time in PyTorch: batch 64, windows of 60
and 30 frames of 42 values, L1 on poses + L1 on frame differences, Adam
lr 5e-4 betas (0.5, 0.999). Prints one JSON line per (threads, window).
usage: fgd_torch.py THREADS..."""
import json
import sys
import time

import torch
from torch import nn


def conv_norm(i, o, k=3, s=1):
    return [nn.Conv1d(i, o, k, s), nn.BatchNorm1d(o), nn.LeakyReLU(0.2)]


class Net(nn.Module):
    def __init__(self, dim, n):
        super().__init__()
        flat = ((n - 8) // 2 + 1 - 2) * 32
        self.enc = nn.Sequential(*conv_norm(dim, 32), *conv_norm(32, 64),
                                 *conv_norm(64, 64, 4, 2), nn.Conv1d(64, 32, 3))
        self.out = nn.Sequential(nn.Linear(flat, 256), nn.BatchNorm1d(256),
                                 nn.Linear(256, 128), nn.BatchNorm1d(128), nn.Linear(128, 32))
        self.pre = nn.Sequential(nn.Linear(32, 64), nn.BatchNorm1d(64), nn.Linear(64, 4 * n))
        self.dec = nn.Sequential(nn.ConvTranspose1d(4, 32, 3), nn.BatchNorm1d(32), nn.LeakyReLU(0.2),
                                 nn.ConvTranspose1d(32, 32, 3), nn.BatchNorm1d(32), nn.LeakyReLU(0.2),
                                 nn.Conv1d(32, 32, 3), nn.Conv1d(32, dim, 3))

    def forward(self, x):
        z = self.out(self.enc(x.transpose(1, 2)).flatten(1))
        y = self.pre(z).view(x.shape[0], 4, -1)
        return self.dec(y).transpose(1, 2)


def main():
    for threads in map(int, sys.argv[1:]):
        torch.set_num_threads(threads)
        for n in (60, 30):
            torch.manual_seed(1)
            net = Net(42, n)
            opt = torch.optim.Adam(net.parameters(), lr=5e-4, betas=(0.5, 0.999))
            x = torch.randn(64, n, 42)
            times = []
            for i in range(60):
                t = time.perf_counter()
                y = net(x)
                loss = (y - x).abs().mean() + ((y[:, 1:] - y[:, :-1]) - (x[:, 1:] - x[:, :-1])).abs().mean()
                opt.zero_grad()
                loss.backward()
                opt.step()
                if i >= 10:
                    times.append((time.perf_counter() - t) * 1e3)
            times.sort()
            print(json.dumps({"system": f"PyTorch {torch.__version__.split('+')[0]} CPU, {threads} thread{'s' if threads > 1 else ''}",
                              "window": n, "step_ms": times[len(times) // 2]}))


main()
