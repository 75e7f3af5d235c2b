"""Draw docs/img/inverted-recovery.png: a free quadcopter started 170 degrees from level under
the geometric law with the projected, clipped thrust, against T = |F| (2.20) and the Euler PD
law (2.16), which both run away."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import cooplift as cl  # noqa: E402

CASES = {"geometric, T = F . R e3 clipped": {},
         "geometric, T = |F| (2.20)": {"attitude.thrust": "norm", "attitude.thrust_clip": False},
         "Euler PD (2.16)": {"attitude.loop": "pd"}}


def main(path="docs/img/inverted-recovery.png"):
    sc = cl.load_scenario("examples/inverted-recovery")
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for label, overrides in CASES.items():
        r = cl.simulate(cl.variant(sc, overrides))
        end = "" if r.ok else f" (stopped at {r.t[-1]:.2f} s: speed bound)"
        a.semilogy(r.t, r["psi_att"][:, 0] + 1e-16, label=label + end)
        b.plot(r.t, r["x"][:, 0, 2], label=label)
    a.set_ylabel("Psi = 0.5 ||R - R_d||^2")
    b.set_ylabel("altitude z (m)")
    b.set_xlabel("time (s)")
    for ax in (a, b):
        ax.grid(alpha=0.3)
    a.legend(fontsize=8)
    fig.suptitle("Recovery from 170 degrees of roll")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
