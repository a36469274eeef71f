"""PyTorch-Python peer of handpose's gaze and combined training loops (bench_training).

The same architecture, data, windows, loss and optimiser as handpose-train with the
repository's configs, written the way a PyTorch user would write it: torch.nn.LSTM from
explicit zero states on windows of the last L rows of the trial (shorter at the trial start),
the LSTM output of each row taken at its last valid step, the dense head, cross-entropy with
Keras class weights (0.2 idle, 1 grasps; mean over the batch), SGD with Nesterov momentum 0.9
and Keras time decay. One epoch = one pass in a seeded random order, batch 32; per-epoch times
of the loop only (no data loading, no validation) go to stdout, one line.

--mode gather: unpacked LSTM, output gathered at each row's last step (what handpose does).
--mode packed: pack_padded_sequence, the idiomatic PyTorch way (O(T^2) backward on CPU).
Combined: the image branch is the frozen small CNN's cached features (2 x F per frame, F =
--image-features / 2), fed as an N x F' matrix; the features are seeded random numbers here,
which costs the dense layers exactly what real features cost.
"""
import argparse
import time

import h5py
import numpy as np
import torch

p = argparse.ArgumentParser()
p.add_argument("data")
p.add_argument("--network", choices=["gaze", "combined"], default="gaze")
p.add_argument("--mode", choices=["gather", "packed"], default="gather")
p.add_argument("--threads", type=int, default=1)
p.add_argument("--epochs", type=int, default=3)
p.add_argument("--seq-len", type=int, default=50)
p.add_argument("--hidden", type=int, default=64)
p.add_argument("--dense", default="256,64")
p.add_argument("--batch", type=int, default=32)
p.add_argument("--lr", type=float, default=1e-2)
p.add_argument("--image-features", type=int, default=0)
a = p.parse_args()

torch.set_num_threads(a.threads)
torch.manual_seed(1)
f = h5py.File(a.data, "r")
g = f["frames/gaze_rel"][...].astype(np.float32)
v = f["frames/gaze_valid"][...].astype(np.float32)
lab = torch.from_numpy(f["frames/label"][...].astype(np.int64))
tr = f["frames/trial"][...]
x = np.concatenate([g, v[:, None]], 1)
valid = v > 0.5
m, s = x[valid, :2].mean(0), x[valid, :2].std(0)
x[:, :2] = (x[:, :2] - m) / s
x = torch.from_numpy(np.ascontiguousarray(x * v[:, None]))
n, L, H = len(lab), a.seq_len, a.hidden
begin = np.zeros(n, np.int64)
start = 0
for i in range(n):
    if i > 0 and tr[i] != tr[i - 1]:
        start = i
    begin[i] = max(start, i + 1 - L)
C = int(lab.max()) + 1
feats = None
if a.network == "combined":
    feats = torch.randn(n, a.image_features, generator=torch.Generator().manual_seed(2))


class Net(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.lstm = torch.nn.LSTM(3, H, 1, batch_first=True)
        layers, width = [], H + (a.image_features if feats is not None else 0)
        for w in [int(t) for t in a.dense.split(",") if t]:
            layers += [torch.nn.Linear(width, w), torch.nn.ReLU()]
            width = w
        self.head = torch.nn.Sequential(*layers, torch.nn.Linear(width, C))

    def forward(self, image, seq, lengths):
        b = seq.shape[0]
        h0 = torch.zeros(1, b, H)
        c0 = torch.zeros(1, b, H)
        if a.mode == "gather":
            out, _ = self.lstm(seq, (h0, c0))
            vec = out.gather(1, (lengths - 1).view(b, 1, 1).expand(b, 1, H)).squeeze(1)
        elif bool((lengths == seq.shape[1]).all()):
            _, (h, _) = self.lstm(seq, (h0, c0))
            vec = h[-1]
        else:
            packed = torch.nn.utils.rnn.pack_padded_sequence(seq, lengths, batch_first=True, enforce_sorted=False)
            _, (h, _) = self.lstm(packed, (h0, c0))
            vec = h[-1]
        return self.head(vec if image is None else torch.cat([image, vec], 1))


net = Net()
opt = torch.optim.SGD(net.parameters(), lr=a.lr, momentum=0.9, nesterov=True)
w = torch.ones(C)
w[0] = 0.2
step = 0
times = []
for e in range(a.epochs):
    order = np.random.default_rng(e).permutation(n)
    t0 = time.perf_counter()
    for b0 in range(0, n, a.batch):
        rows = order[b0:b0 + a.batch]
        trows = torch.from_numpy(rows)
        lengths = rows + 1 - begin[rows]
        T = int(lengths.max())
        idx = np.minimum(begin[rows][:, None] + np.arange(T)[None, :], rows[:, None])
        seq = x[torch.from_numpy(idx.reshape(-1))].view(len(rows), T, 3)
        image = feats[trows] if feats is not None else None
        for group in opt.param_groups:
            group["lr"] = a.lr / (1 + 1e-6 * step)
        opt.zero_grad()
        logits = net(image, seq, torch.from_numpy(lengths))
        y = lab[trows]
        loss = (torch.nn.functional.cross_entropy(logits, y, reduction="none") * w[y]).mean()
        loss.backward()
        opt.step()
        step += 1
        loss.item()
        (logits.argmax(1) == y).sum().item()
    times.append(time.perf_counter() - t0)
print(" ".join("%.6f" % t for t in times))
