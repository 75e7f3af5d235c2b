"""Draw the stability figures of docs/linear-analysis.md and print their boundaries.

    python tools/linear_figures.py     # docs/img/stability-5.5.3-b-*.png
    python tools/linear_figures.py moment [--angle]
        # docs/img/stability-moment-forms.png: (5.16) printed against frame-consistent
        # (docs/payload-attitude.md); --angle also scans the target's yaw angle (7 min)
"""

import math
import sys
from pathlib import Path

import cooplift as cl

IMG = Path(__file__).resolve().parent.parent / "docs" / "img"


def main():
    sc = cl.load_scenario("thesis/5.5.3-b")
    for path, lo, hi, stem in [("control.Gamma", 0.005, 0.1, "gamma"),
                               ("control.payload_attitude.k_Omega", 0.05, 3.0, "k-omega")]:
        r = cl.stability_region(sc, path, lo, hi, points=21)
        print(f"{path}: boundaries {r.boundaries}, stable {r.intervals}, critical {r.slowest}")
        r.plot(IMG / f"stability-5.5.3-b-{stem}.png")
    r = cl.stability_region(sc, "control.Gamma", 0.005, 0.1,
                            "control.payload_attitude.k_Omega", 0.05, 3.0, points=15)
    print(f"map: {len(r.boundaries)} boundary points")
    r.plot(IMG / "stability-5.5.3-b-map.png")


def moment_forms(angle=False):
    """The spectral abscissa over k_Omega_c of 5.5.3-b-stable for the two forms of (5.16)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    base = cl.load_scenario("thesis/5.5.3-b-stable")
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for form, style in [("consistent", "-o"), ("printed", "--s")]:
        sc = cl.variant(base, {"control.payload_attitude.moment": form})
        r = cl.stability_region(sc, "control.payload_attitude.k_Omega", 0.1, 3.0, points=9)
        print(f"k_Omega, {form}: boundaries {r.boundaries}, stable {r.intervals}, "
              f"abscissa {[round(float(a), 4) for a in r.abscissa]}")
        ax.plot(r.grid[0], r.abscissa, style, label=f"(5.16) {form}")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.axvline(1.0, color="grey", ls=":", label="5.5.3-b-stable's k_Omega = 1")
    ax.set_xscale("log")
    ax.set_xlabel("k_Omega_c (N m s)")
    ax.set_ylabel("largest Re(lambda) (1/s)")
    ax.set_title("5.5.3-b-stable (target: 90 deg about z)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(IMG / "stability-moment-forms.png", dpi=110)
    if angle:
        base = cl.load_scenario("thesis/5.5.3-b-stable", {
            "control.payload_attitude.axis": [0, 0, 1],
            "control.payload_attitude.angle": math.pi / 2})
        for form in ["consistent", "printed"]:
            sc = cl.variant(base, {"control.payload_attitude.moment": form})
            r = cl.stability_region(sc, "control.payload_attitude.angle", 0.3, 1.65,
                                    points=10, log=False)
            print(f"angle, {form}: boundaries {r.boundaries}, stable {r.intervals}")


if __name__ == "__main__":
    if sys.argv[1:2] == ["moment"]:
        moment_forms(angle="--angle" in sys.argv)
    else:
        main()
