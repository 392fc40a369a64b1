"""The DAE's training speed in PyTorch, the reference for `dae.sh`: the same
network (45-325-40-325-45, tanh everywhere, dropout 0.1 on the two 325-wide
activations), Gaussian input noise, MSE, Adam (lr 1e-4, eps 1e-8). One step
at batch 128 and one epoch over 3980 frames, median of repeats.
Prints one JSON line per thread setting."""
import json, sys, time

import torch

FRAMES, BATCH = 3980, 128


class Dae(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.enc1, self.enc2 = torch.nn.Linear(45, 325), torch.nn.Linear(325, 40)
        self.dec2, self.dec1 = torch.nn.Linear(40, 325), torch.nn.Linear(325, 45)
        self.drop = torch.nn.Dropout(0.1)

    def forward(self, x):
        h = self.drop(torch.tanh(self.enc1(x)))
        c = torch.tanh(self.enc2(h))
        h = self.drop(torch.tanh(self.dec2(c)))
        return torch.tanh(self.dec1(h))


def median(v):
    v = sorted(v)
    return v[len(v) // 2]


def run(threads):
    torch.set_num_threads(threads)
    torch.manual_seed(1)
    data = torch.rand(FRAMES, 45) * 2 - 1
    noise_std = torch.full((45,), 0.01 * 0.5)
    model = Dae()
    opt = torch.optim.Adam(model.parameters(), lr=1e-4, eps=1e-8)

    def step(x):
        noisy = x + torch.randn_like(x) * noise_std
        opt.zero_grad(set_to_none=True)
        loss = torch.nn.functional.mse_loss(model(noisy), x)
        loss.backward()
        opt.step()
        return loss.item()

    batch = data[:BATCH]
    steps = []
    for i in range(230):
        t = time.perf_counter()
        step(batch)
        if i >= 30:
            steps.append((time.perf_counter() - t) * 1e3)
    epochs = []
    for _ in range(5):
        t = time.perf_counter()
        for s in range(0, FRAMES, BATCH):
            step(data[s:s + BATCH])
        epochs.append(time.perf_counter() - t)
    print(json.dumps({"system": f"PyTorch {torch.__version__} CPU, {threads} thread(s)",
                      "step_ms": round(median(steps), 3), "epoch_s": round(median(epochs), 4)}))


for n in sys.argv[1:] or ["1"]:
    run(int(n))
