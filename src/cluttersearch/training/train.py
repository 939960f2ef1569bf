"""Training of the completion networks (3D-RecGAN losses) with checkpoints and resume.

Losses as in 3D-RecGAN: reconstruction = BCE weighted 0.85 on occupied and 0.15 on empty
voxels; adversarial = WGAN-GP with lambda = 10 on a conditional critic; the generator minimises
80 * reconstruction + 20 * adversarial (the authors' weights), after a warm-up of
adversarial_warmup of the steps on reconstruction alone (the critic is meaningless until the
generator produces shapes); Adam for both networks. A run
writes `checkpoint.pt` every checkpoint_every steps (so a run cut short loses at most one
interval; `resume=True` continues it), a `history.json` of the losses, and at the end the
weights as `model.safetensors` and an ONNX export `model.onnx` for torch-free inference.
Needs PyTorch: `pip install 'cluttersearch[train]'`.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .data import DatasetError, load_dataset
from .model import CompletionNet, Critic, gradient_penalty, torch, weighted_bce


class CheckpointError(DatasetError):
    """A checkpoint.pt that `--resume` cannot read as one this tool wrote (loaded with
    torch.load(weights_only=True): tensors and plain values only, never code)."""


VARIANTS = {"recgan": False, "free": True}  # name -> uses the free-space encoder


@dataclass(frozen=True)
class TrainConfig:
    variant: str = "free"
    steps: int = 2000
    batch_size: int = 8
    learning_rate: float = 1e-4
    betas: tuple[float, float] = (0.5, 0.9)
    reconstruction_weight: float = 80.0
    adversarial_weight: float = 20.0
    gp_lambda: float = 10.0
    adversarial_warmup: float = 0.2  # of the steps trained on reconstruction alone
    checkpoint_every: int = 200
    seed: int = 0
    threads: int = 2


def _batches(n: int, batch: int, rng: np.random.Generator):
    while True:
        order = rng.permutation(n)
        for k in range(0, n - batch + 1, batch):
            yield order[k:k + batch]


def _load_datasets(paths: list[Path]) -> dict[str, np.ndarray]:
    """The examples of several make-data files, concatenated (same grid side)."""
    parts = [load_dataset(p) for p in paths]
    shapes = {p: d["partial"].shape[1:] for p, d in zip(paths, parts, strict=True)}
    if len(set(shapes.values())) > 1:
        raise DatasetError("datasets of different grid sizes: "
                         + ", ".join(f"{p} {s}" for p, s in shapes.items()))
    return {k: np.concatenate([d[k] for d in parts]) for k in ("partial", "free", "gt")}


def _resume(checkpoint: Path, generator, critic, g_opt, c_opt, rng: np.random.Generator
            ) -> tuple[int, list, float]:
    """Load a checkpoint this tool wrote into the networks, optimisers and generators;
    returns (step, history, elapsed seconds). CheckpointError for anything else."""
    try:  # tensors and plain values only: a checkpoint cannot run code when loaded
        state = torch.load(checkpoint, weights_only=True)
    except Exception as exc:  # torch raises UnpicklingError, RuntimeError, EOFError, ...
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CheckpointError(f"{checkpoint}: not a training checkpoint this tool wrote "
                              f"({first}); delete it to start over") from None
    missing = {"generator", "critic", "g_opt", "c_opt", "step", "history", "elapsed_s",
               "rng", "torch_rng"} - set(state if isinstance(state, dict) else ())
    if missing:
        raise CheckpointError(f"{checkpoint}: not a training checkpoint this tool wrote "
                              f"(missing {sorted(missing)}); delete it to start over")
    generator.load_state_dict(state["generator"])
    critic.load_state_dict(state["critic"])
    g_opt.load_state_dict(state["g_opt"])
    c_opt.load_state_dict(state["c_opt"])
    rng.bit_generator.state = state["rng"]
    torch.set_rng_state(state["torch_rng"])
    return state["step"], state["history"], state["elapsed_s"]


def _training_step(generator, critic, g_opt, c_opt, x, f, y, config: TrainConfig, step: int
                   ) -> dict[str, float]:
    """One critic and one generator update on a batch (x partial, f free, y truth: (B, 1, n,
    n, n) float32); returns the losses."""
    fake = generator(x, f if generator.use_free else None)
    c_opt.zero_grad()
    c_loss = (critic(x, fake.detach()).mean() - critic(x, y).mean()
              + config.gp_lambda * gradient_penalty(critic, x, y, fake.detach()))
    c_loss.backward()
    c_opt.step()
    g_opt.zero_grad()
    recon = weighted_bce(fake, y)
    adversarial = -critic(x, fake).mean()
    adversarial_weight = (config.adversarial_weight
                          if step >= config.adversarial_warmup * config.steps else 0.0)
    g_loss = config.reconstruction_weight * recon + adversarial_weight * adversarial
    g_loss.backward()
    g_opt.step()
    return {"reconstruction": float(recon.detach()), "adversarial": float(adversarial.detach()),
            "critic": float(c_loss.detach())}


def train(data_path: str | Path | list, out_dir: str | Path, config: TrainConfig,
          resume: bool = False, progress=print) -> dict:
    """Train one variant on one dataset written by make-data, or several together; returns
    the final record."""
    if config.variant not in VARIANTS:
        raise ValueError(f"unknown variant {config.variant!r} (expected {', '.join(VARIANTS)})")
    torch.set_num_threads(config.threads)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [Path(p) for p in (data_path if isinstance(data_path, list | tuple)
                               else [data_path])]
    data = _load_datasets(paths)
    data_path = " ".join(str(p) for p in paths)  # as recorded in the checkpoint and history
    partial = torch.from_numpy(data["partial"][:, None].astype(np.float32))
    free = torch.from_numpy(data["free"][:, None].astype(np.float32))
    gt = torch.from_numpy(data["gt"][:, None].astype(np.float32))
    n = len(partial)
    if n < config.batch_size:
        raise DatasetError(f"{data_path}: {n} examples, fewer than one batch of "
                         f"{config.batch_size}")
    torch.manual_seed(config.seed)
    generator = CompletionNet(VARIANTS[config.variant])
    critic = Critic()
    critic(partial[:1], gt[:1])  # materialise the lazy layer
    g_opt = torch.optim.Adam(generator.parameters(), config.learning_rate, config.betas)
    c_opt = torch.optim.Adam(critic.parameters(), config.learning_rate, config.betas)
    rng = np.random.default_rng(config.seed)
    step, history, elapsed = 0, [], 0.0
    checkpoint = out / "checkpoint.pt"
    if resume and checkpoint.exists():
        step, history, elapsed = _resume(checkpoint, generator, critic, g_opt, c_opt, rng)
        progress(f"resumed {checkpoint} at step {step}")
    batches = _batches(n, config.batch_size, rng)
    started = time.perf_counter() - elapsed

    def save() -> None:
        tmp = checkpoint.with_suffix(".tmp")
        torch.save({"generator": generator.state_dict(), "critic": critic.state_dict(),
                    "g_opt": g_opt.state_dict(), "c_opt": c_opt.state_dict(), "step": step,
                    "history": history, "elapsed_s": time.perf_counter() - started,
                    "rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
                    "config": asdict(config), "data": str(data_path)}, tmp)
        tmp.replace(checkpoint)

    while step < config.steps:
        idx = torch.from_numpy(next(batches))
        x, f, y = partial[idx], free[idx], gt[idx]
        history.append({"step": step + 1, **_training_step(generator, critic, g_opt, c_opt,
                                                           x, f, y, config, step)})
        step += 1
        if step % 50 == 0 or step == config.steps:
            progress(f"step {step}/{config.steps}: reconstruction "
                     f"{history[-1]['reconstruction']:.4f}, critic {history[-1]['critic']:.3f}, "
                     f"{time.perf_counter() - started:.0f} s")
        if step % config.checkpoint_every == 0:
            save()
    save()
    export(generator, out, data["partial"].shape[-1])
    record = {"variant": config.variant, "steps": step, "examples": n,
              "seconds": round(time.perf_counter() - started, 1), "config": asdict(config),
              "data": str(data_path), "final_reconstruction": history[-1]["reconstruction"]}
    (out / "history.json").write_text(json.dumps({"record": record, "history": history}))
    return record


def export(generator: CompletionNet, out: Path, side: int) -> None:
    """Write model.safetensors and model.onnx (inputs occupied, free; output probability) for
    grids of side^3 voxels (stored in the safetensors metadata as "resolution")."""
    from safetensors.torch import save_file

    generator.eval()
    save_file({k: v.contiguous() for k, v in generator.state_dict().items()},
              out / "model.safetensors", metadata={"use_free": str(generator.use_free),
                                                   "resolution": str(side)})
    dummy = torch.zeros(1, 1, side, side, side)

    class Both(torch.nn.Module):
        def __init__(self, net):
            super().__init__()
            self.net = net

        def forward(self, occupied, free):
            return self.net(occupied, free if self.net.use_free else None)

    torch.onnx.export(Both(generator), (dummy, dummy), str(out / "model.onnx"),
                      input_names=["occupied", "free"], output_names=["probability"],
                      dynamic_axes={"occupied": {0: "batch"}, "free": {0: "batch"},
                                    "probability": {0: "batch"}}, dynamo=False)
