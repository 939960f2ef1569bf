"""The shape-completion networks (paper section 4.2, figure 4): 3D-RecGAN and the variant with
a known-free-space encoder. Needs PyTorch: `pip install 'cluttersearch[train]'`.

Generator for n^3 grids (n = 32 by default, 64 supported): one encoder per input grid (occupied;
and, with use_free, free), each five 3-D convolutions (four of kernel 4, stride 2, halving the
grid down to n/16, and one of kernel 3 at that size), LeakyReLU 0.2; the bottlenecks are
concatenated; the decoder has one convolution of kernel 3 and four up-convolutions of kernel 4,
stride 2, back to n, with ReLU between them, the last one giving a single channel and a
sigmoid (as 3D-RecGAN's decoder ends), with skip connections from every encoder level to the
decoder level of the same size. (An earlier version ended with 8 channels and a 1x1x1
convolution: that last up-convolution at n^3 cost over half of the inference time.) The conditional
discriminator (a WGAN critic) sees the input occupancy and a completed or true grid.
Input and output tensors: (B, 1, n, n, n) float32 in [0, 1].
"""

from __future__ import annotations

from ..completion.infer import OCCUPIED_WEIGHT  # torch-free; the output threshold depends on it

try:
    import torch
    from torch import nn
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("shape-completion training needs PyTorch: "
                      "pip install 'cluttersearch[train]'") from exc

CHANNELS = (8, 16, 32, 64)


class Encoder(nn.Module):
    def __init__(self, channels=CHANNELS):
        super().__init__()
        layers, c_in = [], 1
        for c in channels:
            layers.append(nn.Sequential(nn.Conv3d(c_in, c, 4, stride=2, padding=1),
                                        nn.LeakyReLU(0.2)))
            c_in = c
        self.down = nn.ModuleList(layers)
        self.bottom = nn.Sequential(nn.Conv3d(c_in, c_in, 3, padding=1), nn.LeakyReLU(0.2))

    def forward(self, x):
        skips = []
        for layer in self.down:
            x = layer(x)
            skips.append(x)
        return self.bottom(x), skips


class CompletionNet(nn.Module):
    """use_free=False: 3D-RecGAN's generator; True: with the free-space encoder."""

    def __init__(self, use_free: bool, channels=CHANNELS):
        super().__init__()
        self.use_free = use_free
        self.occupied_encoder = Encoder(channels)
        self.free_encoder = Encoder(channels) if use_free else None
        k = 2 if use_free else 1
        top = channels[-1]
        self.middle = nn.Sequential(nn.Conv3d(k * top, top, 3, padding=1), nn.ReLU())
        ups, c_in = [], top
        outs = list(reversed(channels))[1:] + [1]
        for i, (c_skip, c_out) in enumerate(zip(reversed(channels), outs, strict=True)):
            last = i == len(outs) - 1  # no ReLU before the sigmoid
            ups.append(nn.Sequential(
                nn.ConvTranspose3d(c_in + k * c_skip, c_out, 4, stride=2, padding=1),
                nn.Identity() if last else nn.ReLU()))
            c_in = c_out
        self.up = nn.ModuleList(ups)

    def forward(self, occupied, free=None):
        x, skips = self.occupied_encoder(occupied)
        if self.use_free:
            if free is None:
                raise ValueError("this network needs the free-space grid")
            y, free_skips = self.free_encoder(free)
            x = torch.cat([x, y], 1)
            skips = [torch.cat([a, b], 1) for a, b in zip(skips, free_skips, strict=True)]
        x = self.middle(x)
        for layer, skip in zip(self.up, reversed(skips), strict=True):
            x = layer(torch.cat([x, skip], 1))
        return torch.sigmoid(x)


class Critic(nn.Module):
    """Conditional WGAN critic: (input occupancy, completed grid) -> (B,) score."""

    def __init__(self, channels=CHANNELS):
        super().__init__()
        layers, c_in = [], 2
        for c in channels:
            layers += [nn.Conv3d(c_in, c, 4, stride=2, padding=1), nn.LeakyReLU(0.2)]
            c_in = c
        self.body = nn.Sequential(*layers)
        self.score = nn.LazyLinear(1)

    def forward(self, condition, grid):
        x = self.body(torch.cat([condition, grid], 1))
        return self.score(x.flatten(1)).squeeze(1)


def weighted_bce(prediction, target, occupied_weight: float = OCCUPIED_WEIGHT):
    """3D-RecGAN's reconstruction loss: BCE weighted 0.85 on occupied, 0.15 on empty voxels,
    summed over the voxels of a grid and averaged over the batch (as 3D-RecGAN does: with a
    per-voxel mean the critic's gradient would outweigh it by the voxel count)."""
    eps = 1e-7
    p = prediction.clamp(eps, 1 - eps)
    loss = -(occupied_weight * target * torch.log(p)
             + (1 - occupied_weight) * (1 - target) * torch.log(1 - p))
    return loss.flatten(1).sum(dim=1).mean()


def gradient_penalty(critic, condition, real, fake):
    """WGAN-GP term (Gulrajani et al. 2017) on random interpolates."""
    alpha = torch.rand(real.shape[0], 1, 1, 1, 1, device=real.device)
    mixed = (alpha * real + (1 - alpha) * fake).requires_grad_(True)
    score = critic(condition, mixed)
    grad, = torch.autograd.grad(score.sum(), mixed, create_graph=True)
    return ((grad.flatten(1).norm(dim=1) - 1) ** 2).mean()
