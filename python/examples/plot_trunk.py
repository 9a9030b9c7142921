"""The 3-tendon trunk's workspace from Python: the boundary (the paper's Algorithm 1) plotted
over a forward cloud (equilibria of a tension grid), in three views and in 3D, saved as a
figure.

    python python/examples/plot_trunk.py                      # trunk-3-tendons, 72 x 12 rays
    python python/examples/plot_trunk.py --scenario scenarios/trunk-small.toml --n-z 24 --n-x 4

On the default trunk (12078 free DOFs) the 864-ray boundary took 318 s on two idle cores (the
README's "Workspace boundary"); the 6^3-point cloud adds about a minute; trunk-small takes
seconds.
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt
import numpy as np

import softreach

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "trunk-3-tendons.toml"))
    ap.add_argument("--n-z", type=int, default=None, help="rays per great circle")
    ap.add_argument("--n-x", type=int, default=None, help="great circles")
    ap.add_argument("--nd", type=int, default=6, help="cloud: grid values per tendon")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("-o", "--out", default="out/trunk-workspace.png")
    a = ap.parse_args()

    sc = softreach.Scenario.load(a.scenario)
    print(sc, sc.mesh())
    b = sc.boundary(n_z=a.n_z, n_x=a.n_x, threads=a.threads)  # progress bar on a terminal
    cloud = sc.forward(nd=a.nd, threads=a.threads, progress=True)
    ok = b.labels == "boundary"
    p, c = b.points[ok] * 1e3, cloud.points[cloud.converged] * 1e3  # mm
    vol = "no surface" if b.volume is None else f"volume {b.volume * 1e6:.2f} cm^3"
    print(f"{ok.sum()} boundary points, {len(c)} cloud points, {vol}")

    fig = plt.figure(figsize=(13, 4.2))
    views = [(0, 1, "x", "y"), (2, 1, "z", "y"), (2, 0, "z", "x")]
    for k, (i, j, xi, yj) in enumerate(views):
        ax = fig.add_subplot(1, 4, k + 1)
        ax.scatter(c[:, i], c[:, j], s=2, c="0.7", label="forward cloud")
        ax.scatter(p[:, i], p[:, j], s=4, c=b.distance[ok], cmap="viridis",
                   label="boundary")
        ax.set_xlabel(f"{xi} (mm)")
        ax.set_ylabel(f"{yj} (mm)")
        ax.set_aspect("equal", adjustable="datalim")
        if k == 0:
            ax.legend(loc="best", fontsize=7, markerscale=3)
    ax = fig.add_subplot(1, 4, 4, projection="3d")
    ax.scatter(c[:, 0], c[:, 1], c[:, 2], s=1, c="0.7")
    s = b.surface
    if s is not None:
        v = s.vertices * 1e3
        ax.plot_trisurf(v[:, 0], v[:, 1], v[:, 2], triangles=s.triangles, alpha=0.5,
                        color="tab:blue", linewidth=0)
    else:
        ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=3)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    fig.suptitle(f"{pathlib.Path(a.scenario).name}: boundary ({len(b)} solves) over "
                 f"{len(c)} forward equilibria")
    fig.tight_layout()
    out = pathlib.Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")
    # The boundary reaches at least as far from the rest tip as any cloud point (mm).
    tip = sc.solve().effector * 1e3
    print(f"reach from the rest tip: cloud {np.linalg.norm(c - tip, axis=1).max():.1f} mm, "
          f"boundary {np.linalg.norm(p - tip, axis=1).max():.1f} mm")


if __name__ == "__main__":
    main()
