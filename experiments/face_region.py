"""Draws the face region FD is measured on (``docs/face_region.png``).

The sampled surface points of the face region (eyes, nose, mouth and the
ears, ``doffsim.metrics.face_region``) of a 5th-percentile female and a
95th-percentile male, in the head's frame, from the front and the side,
over the face landmarks. Run: ``python experiments/face_region.py [OUT.png]``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from doffsim import build_scene, sample_face_region


def main(out: Path) -> None:
    """Draws both subjects' face regions to ``out``."""
    fig, axes = plt.subplots(2, 2, figsize=(8, 8), dpi=110)
    for row, name in enumerate(("p5-female", "p95-male")):
        model, handle = build_scene(name, (0.9, 0.0, math.pi))
        region = sample_face_region(model, handle)
        p = region.points_head
        sites = model.site_pos[handle.human.face_sites]
        for col, (a, b, label) in enumerate(((1, 2, "front (y, z)"), (0, 2, "side (x, z)"))):
            ax = axes[row, col]
            ax.scatter(p[:, a], p[:, b], s=1.5, c=p[:, 0], cmap="viridis")
            ax.scatter(sites[:, a], sites[:, b], s=18, c="red", marker="x", label="landmarks")
            ax.set_aspect("equal")
            ax.set_title(f"{name}: {label}, {len(p)} points")
            ax.set_xlabel("[m]")
            ax.grid(True, alpha=0.3)
            if col == 0:
                ax.invert_xaxis()  # the subject's left on the viewer's right
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/face_region.png"))
