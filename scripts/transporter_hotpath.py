"""The Transporter's training step against eager PyTorch and against this machine's floor.

Issue 13 asks for the project's Transporter iteration (fp32, batch 1, paper size, 320x160)
to take at most 0.7x an eager PyTorch implementation of the same network, or, where that is
below the floor, at most 1.2x the floor. The floor is the step's true FLOPs (`tptf
complexity`, convention "true-step": what the code executes, FFTs included) over this
machine's measured fp32 rate. This script measures every term on one machine, one after
another, and writes them with the computation:

1. the eager step: the same three ResNet43-8s (attention on the observation padded to a
   square, key on the observation padded by half the crop, query on the 36 rotated crops
   around the pick, crops taken before the network), the same FFT cross-correlation, the
   two cross-entropy losses and one Adam update, written the way a PyTorch user would;
2. the fp32 rates of a 2048x2048 matmul and of a 64-channel 3x3 convolution at 160x320
   (forward and backward), with the same torch threads;
3. the project's step, from a `tptf bench` report (`--ours`), and the true FLOPs, from
   `tptf complexity --model transporter --json --no-memory` run here.

Run it through `make hotpath` on a quiet machine (nothing else running): a few minutes.

    python scripts/transporter_hotpath.py --ours REPORT.json [--iterations N] [--out F]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import time
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from ravens_sim.provenance import cpu_times, provenance, steal_fraction, write_json_atomic

ROOT = Path(__file__).resolve().parent.parent
# The observation the project's `tptf bench` times: rows x columns (docs/benchmark.md §3).
HEIGHT, WIDTH = 320, 160
CROP, ROTATIONS = 64, 36


def conv(cin: int, cout: int, kernel: int, stride: int) -> nn.Conv2d:
    """A 'same'-padded convolution with bias."""
    return nn.Conv2d(cin, cout, kernel, stride, kernel // 2)


class Bottleneck(nn.Module):
    """1x1 (stride s) -> ReLU -> 3x3 -> ReLU -> 1x1, plus a shortcut (1x1 conv or identity)."""

    def __init__(self, cin: int, filters: tuple[int, int, int], stride: int, relu: bool,
                 projection: bool):
        super().__init__()
        self.c1 = conv(cin, filters[0], 1, stride)
        self.c2 = conv(filters[0], filters[1], 3, 1)
        self.c3 = conv(filters[1], filters[2], 1, 1)
        self.shortcut = conv(cin, filters[2], 1, stride) if projection else None
        self.relu = relu

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.c3(F.relu(self.c2(F.relu(self.c1(x)))))
        y = y + (self.shortcut(x) if self.shortcut is not None else x)
        return F.relu(y) if self.relu else y


class ResNet43(nn.Module):
    """ResNet43-8s: 3x3 stem and eight stages of (conv block, identity block)."""

    def __init__(self, cin: int, cout: int, b: int):
        super().__init__()
        self.stem = conv(cin, b, 3, 1)
        plan = [((b, b, b), 1, False, True), ((2 * b,) * 3, 2, False, True),
                ((4 * b,) * 3, 2, False, True), ((8 * b,) * 3, 2, False, True),
                ((4 * b,) * 3, 1, False, True), ((2 * b,) * 3, 1, True, True),
                ((b,) * 3, 1, True, True), ((b // 4, b // 4, cout), 1, True, False)]
        self.stages = nn.ModuleList()
        self.upsample = []
        width = b
        for filters, stride, up, relu in plan:
            self.stages.append(nn.Sequential(Bottleneck(width, filters, stride, relu, True),
                                             Bottleneck(filters[2], filters, 1, relu, False)))
            self.upsample.append(up)
            width = filters[2]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = F.relu(self.stem(x))
        for stage, up in zip(self.stages, self.upsample, strict=True):
            if up:
                x = F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=False)
            x = stage(x)
        return x


class EagerTransporter(nn.Module):
    """Attention 6->1, key 6->3, query 6->3, FFT correlation: the project's Transporter."""

    def __init__(self, b: int):
        super().__init__()
        self.attention, self.key, self.query = ResNet43(6, 1, b), ResNet43(6, 3, b), ResNet43(6, 3, b)
        self.angles = [2 * math.pi * i / ROTATIONS for i in range(ROTATIONS)]

    def crops(self, img: torch.Tensor, row: int, col: int) -> torch.Tensor:
        """[1, 6, H, W] -> [R, 6, c, c]: a window around (row, col) rotated R times (nearest)."""
        half = CROP // 2
        win = img[:, :, row - half:row + half, col - half:col + half].expand(ROTATIONS, -1, -1, -1)
        cos = torch.tensor([math.cos(a) for a in self.angles])
        sin = torch.tensor([math.sin(a) for a in self.angles])
        theta = torch.stack([torch.stack([cos, -sin, torch.zeros(ROTATIONS)], 1),
                             torch.stack([sin, cos, torch.zeros(ROTATIONS)], 1)], 1)
        grid = F.affine_grid(theta, [ROTATIONS, 6, CROP, CROP], align_corners=False)
        return F.grid_sample(win, grid, mode="nearest", align_corners=False)

    def forward(self, obs: torch.Tensor, pick: tuple[int, int]) -> tuple[torch.Tensor, torch.Tensor]:
        h, w = obs.shape[-2:]
        side = max(h, w)
        # attention: pad to a square, run, remove the padding -> [H, W]
        top, left = (side - h) // 2, (side - w) // 2
        sq = F.pad(obs, (left, side - w - left, top, side - h - top))
        pick_logits = self.attention(sq)[0, 0, top:top + h, left:left + w]
        # transport: pad by half the crop -> key map, rotated crops -> query kernels
        p = CROP // 2
        img = F.pad(obs, (p, p, p, p))
        key = self.key(img)
        kernels = F.pad(self.query(self.crops(img, pick[0] + p, pick[1] + p)), (0, 1, 0, 1))
        hp, wp = img.shape[-2:]
        kf = torch.fft.rfft2(key, s=(hp, wp))
        wf = torch.fft.rfft2(kernels, s=(hp, wp))
        full = torch.fft.irfft2((kf * wf.conj()).sum(1), s=(hp, wp))
        place_logits = full[:, :h, :w]
        return pick_logits, place_logits


def eager_step_seconds(iterations: int, base_width: int) -> list[float]:
    """Wall seconds of `iterations` + 1 training steps (the first, warm-up, dropped)."""
    torch.manual_seed(0)
    model = EagerTransporter(base_width)
    opt = torch.optim.Adam(model.parameters(), lr=1e-4)
    obs = torch.randn(1, 6, HEIGHT, WIDTH)
    pick, place, rot = (HEIGHT // 3, WIDTH // 2), (2 * HEIGHT // 3, WIDTH // 3), 5
    times = []
    for _ in range(iterations + 1):
        t0 = time.perf_counter()
        pick_logits, place_logits = model(obs, pick)
        loss = (F.cross_entropy(pick_logits.reshape(1, -1),
                                torch.tensor([pick[0] * WIDTH + pick[1]]))
                + F.cross_entropy(place_logits.reshape(1, -1),
                                  torch.tensor([(rot * HEIGHT + place[0]) * WIDTH + place[1]])))
        opt.zero_grad()
        loss.backward()
        opt.step()
        times.append(time.perf_counter() - t0)
    return times[1:]


def rate(fn, flops: float, repeats: int) -> float:
    """GFLOP/s of `fn` (one warm-up call, then the median of `repeats`)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return flops / statistics.median(times) / 1e9


def measured_rates() -> dict:
    """This machine's fp32 matmul and 3x3-convolution rates, in GFLOP/s."""
    n = 2048
    a, b = torch.randn(n, n), torch.randn(n, n)
    x = torch.randn(1, 64, 160, 320, requires_grad=True)
    w = torch.randn(64, 64, 3, 3, requires_grad=True)
    conv_flops = 2 * 64 * 64 * 9 * 160 * 320
    return {
        "matmul_2048_gflops": rate(lambda: a @ b, 2 * n ** 3, 10),
        "conv3x3_64ch_160x320_fwd_bwd_gflops": rate(
            lambda: F.conv2d(x, w, padding=1).sum().backward(), 3 * conv_flops, 5),
    }


def true_step_gflops() -> float:
    """Total (forward + backward) true-step GFLOPs of the paper-size Transporter."""
    out = subprocess.run([str(ROOT / "target" / "release" / "tptf"), "complexity", "--model",
                          "transporter", "--json", "--no-memory"],
                         cwd=ROOT, check=True, capture_output=True, text=True).stdout
    return json.loads(out)["models"][0]["true_step"]["total_gflops"]


def ours_seconds(report: Path) -> tuple[float, dict]:
    """The fp32 batch-1 Transporter median of a `tptf bench` report, and its provenance."""
    data = json.loads(report.read_text())
    for row in data["rows"]:
        if (row["model"], row["precision"], row["batch"]) == ("transporter", "fp32", 1):
            return row["median_s"], data["provenance"]
    raise SystemExit(f"{report}: field `rows` has no transporter fp32 batch-1 row")


def main():
    """Measure, compute the ratios, write the report atomically."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ours", type=Path, required=True, help="a `tptf bench` report")
    parser.add_argument("--iterations", type=int, default=4, help="timed eager steps")
    parser.add_argument("--out", type=Path, required=True, help="output JSON")
    args = parser.parse_args()
    ours, ours_prov = ours_seconds(args.ours)
    before = cpu_times()
    eager = eager_step_seconds(args.iterations, base_width=64)
    rates = measured_rates()
    stolen = steal_fraction(before, cpu_times())
    gflops = true_step_gflops()
    eager_median = statistics.median(eager)
    best_rate = max(rates.values())
    floor = gflops / best_rate
    target = 0.7 * eager_median
    report = {
        "what": "Transporter training step (paper size, 320x160, fp32, batch 1): ours against "
                "eager PyTorch and against the floor (true-step FLOPs / best measured fp32 rate)",
        "eager_pytorch": {"seconds": eager, "median_s": eager_median, "torch": torch.__version__},
        # The share of the machine's time the hypervisor stole while the eager steps and the
        # rates were timed (ours: the rows' own steal_fraction in the bench report).
        "steal_fraction": stolen,
        "ours": {"median_s": ours, "report": str(args.ours), "report_provenance": ours_prov},
        "rates": rates,
        "true_step_total_gflops": gflops,
        "floor_s": floor,
        "computation": f"floor = {gflops:.1f} GFLOP / {best_rate:.1f} GFLOP/s = {floor:.2f} s; "
                       f"0.7 x eager = 0.7 x {eager_median:.2f} s = {target:.2f} s",
        "ours_over_eager": ours / eager_median,
        "ours_over_floor": ours / floor,
        "target": "0.7x eager" if target >= floor else "1.2x floor (0.7x eager is below it)",
        "meets_target": ours <= target if target >= floor else ours <= 1.2 * floor,
        "provenance": provenance(torch_threads=torch.get_num_threads()),
    }
    write_json_atomic(args.out, report)
    print(json.dumps({k: v for k, v in report.items() if k != "provenance"}, indent=2))


if __name__ == "__main__":
    main()
