"""One observation of the simulated camera: the depth noise model's numba kernel against its
numpy original (the test's reference), the renderer's two passes against mujoco.Renderer's
three (colour, depth, segmentation), and the whole `SimWorld.observe`, on scene D1.

    python benchmarks/bench_observe.py [--scene D1] [--repeats 20]

Prints the median seconds of each and the ratios, measured in this run. Each pair gives the
same images (tests/sensing/test_noise.py, tests/sensing/test_camera.py). Absolute times are
this machine's.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests' reference

from cluttersearch.sensing.noise import KinectNoise  # noqa: E402
from cluttersearch.world.scene import find_scene, load_scene  # noqa: E402
from cluttersearch.world.sim import SimWorld  # noqa: E402
from tests.sensing.test_noise import drop_probability_reference  # noqa: E402


def median_s(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def reference_apply(noise: KinectNoise, depth: np.ndarray, K: np.ndarray,
                    rng: np.random.Generator) -> np.ndarray:
    """KinectNoise.apply with the numpy dropout probability (the model before 0.3.0)."""
    z = depth.astype(np.float64)
    gauss = rng.standard_normal(z.shape)
    drop = rng.random(z.shape) < drop_probability_reference(z, K, noise)
    sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2
    return np.where((z > 0) & ~drop, z + gauss * sigma, 0.0).astype(np.float32)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="D1")
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    scene = load_scene(find_scene(args.scene))
    with SimWorld(scene, np.random.default_rng(0)) as world:
        _, depth, _ = world.renderer.render(world.data)
        noise = KinectNoise()
        fast = noise.apply(depth, world.K, np.random.default_rng(1))  # compiles the kernel
        slow = reference_apply(noise, depth, world.K, np.random.default_rng(1))
        same = bool(np.array_equal(fast, slow))
        kernel = median_s(lambda: noise.apply(depth, world.K, np.random.default_rng(1)),
                          args.repeats)
        numpy_ = median_s(lambda: reference_apply(noise, depth, world.K,
                                                  np.random.default_rng(1)), args.repeats)
        observe = median_s(world.observe, args.repeats)
        render = median_s(lambda: world.renderer.render(world.data), args.repeats)
        reference = getattr(world.renderer, "render_reference", None)
        three = median_s(lambda: reference(world.data), args.repeats) if reference else None
    h, w = depth.shape
    print(f"scene {scene.name}, {w} x {h}, renderer {world.renderer.name}, {args.repeats} "
          f"repeats (same frame from both: {same})")
    print(f"  depth noise: numpy {numpy_ * 1e3:.1f} ms, kernel {kernel * 1e3:.1f} ms; "
          f"numpy / kernel = {numpy_ / kernel:.1f}x")
    print(f"  observe (render + noise + labels): {observe * 1e3:.0f} ms, of which render "
          f"{render * 1e3:.0f} ms")
    if three is not None:
        print(f"  render: two passes {render * 1e3:.0f} ms, mujoco.Renderer's three "
              f"{three * 1e3:.0f} ms; three / two = {three / render:.2f}x")


if __name__ == "__main__":
    main()
