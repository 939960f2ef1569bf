"""The convex prism and its grasps."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.planning.prism import object_prism, prism_grasps


def test_box_prism_and_grasps():
    xs, ys, zs = np.meshgrid(np.arange(-0.025, 0.03, 0.01), np.arange(-0.075, 0.08, 0.01),
                             np.arange(0.005, 0.1, 0.01), indexing="ij")
    centres = np.column_stack([xs.ravel(), ys.ravel(), zs.ravel()])
    prism = object_prism(centres, 0.01)
    assert prism.zmin == pytest.approx(0.0) and prism.zmax == pytest.approx(0.1)
    grasps = prism_grasps(prism, max_opening=0.14)
    # the two long edges (16 cm) give grasps closing across the 6 cm width; the short edges'
    # grasps would need 16 cm + margin > opening
    assert len(grasps) == 2
    for g in grasps:
        assert g.width == pytest.approx(0.06, abs=1e-6)
        assert abs(np.cos(g.yaw)) == pytest.approx(1.0, abs=1e-6)  # closing along x
        assert g.position[:2] == pytest.approx([0.0, 0.0], abs=1e-6)
    assert grasps[0].edge_length >= grasps[-1].edge_length
