"""Draw the stability figures of docs/linear-analysis.md and print their boundaries.

    python tools/linear_figures.py     # docs/img/stability-5.5.3-b-*.png
"""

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


if __name__ == "__main__":
    main()
