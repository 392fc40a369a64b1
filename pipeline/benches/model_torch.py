"""The gesture model's training speed in PyTorch, the reference for
`model.sh`: the paper's network as `stages/nn/src/models/bilstm/` builds it
(per step Dense 412 -> 512 + ReLU, BatchNorm over batch x steps, Dropout
0.5; two BiLSTM layers of 128; the context from the second layer's last
forward and first backward states through Dense 128 + tanh; a decoder whose
two directions each read the context up to the centre step; Dense 40 at the
centre), MSE, Adam (lr 3e-4, eps 1e-8). One step on 31-frame windows,
median of repeats. Prints one JSON line per thread setting.
  usage: model_torch.py BATCH THREADS..."""
import json, sys, time

import torch

INPUT, WINDOW, DENSE, HIDDEN, CONTEXT, OUTPUT = 412, 31, 512, 128, 128, 40


class GestureNet(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.front = torch.nn.Linear(INPUT, DENSE)
        self.norm = torch.nn.BatchNorm1d(DENSE)
        self.drop = torch.nn.Dropout(0.5)
        self.enc = torch.nn.LSTM(DENSE, HIDDEN, num_layers=2, bidirectional=True, batch_first=True)
        self.ctx = torch.nn.Linear(2 * HIDDEN, CONTEXT)
        self.dec_fw = torch.nn.LSTM(CONTEXT, HIDDEN, batch_first=True)
        self.dec_bw = torch.nn.LSTM(CONTEXT, HIDDEN, batch_first=True)
        self.out = torch.nn.Linear(2 * HIDDEN, OUTPUT)

    def forward(self, x):  # x: batch x window x input
        b, t, _ = x.shape
        f = torch.relu(self.front(x)).reshape(b * t, DENSE)
        f = self.drop(self.norm(f)).reshape(b, t, DENSE)
        h, _ = self.enc(f)
        c = torch.tanh(self.ctx(torch.cat([h[:, -1, :HIDDEN], h[:, 0, HIDDEN:]], dim=1)))
        steps = c.unsqueeze(1).expand(b, t // 2 + 1, CONTEXT)
        fw, _ = self.dec_fw(steps)
        bw, _ = self.dec_bw(steps)
        return self.out(torch.cat([fw[:, -1], bw[:, -1]], dim=1))


def median(v):
    v = sorted(v)
    return v[len(v) // 2]


def run(batch, threads):
    torch.set_num_threads(threads)
    torch.manual_seed(1)
    model = GestureNet()
    opt = torch.optim.Adam(model.parameters(), lr=3e-4, eps=1e-8)
    x = torch.randn(batch, WINDOW, INPUT)
    y = torch.randn(batch, OUTPUT)
    times = []
    for i in range(13):
        t = time.perf_counter()
        opt.zero_grad()
        loss = torch.nn.functional.mse_loss(model(x), y)
        loss.backward()
        opt.step()
        if i >= 3:
            times.append((time.perf_counter() - t) * 1e3)
    return median(times)


batch = int(sys.argv[1])
for threads in sorted({int(a) for a in sys.argv[2:]} or {1}):
    print(json.dumps({"system": f"PyTorch {torch.__version__} CPU, {threads} thread(s)",
                      "batch": batch, "step_ms": run(batch, threads)}))
