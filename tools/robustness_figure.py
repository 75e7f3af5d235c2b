"""Draw the robustness figures of docs/robustness.md and print their numbers.

docs/img/robustness-gust.png: a 2 s 1-cos gust at t = 12 s, lateral (y) or vertical (z), of
amplitude 0-10 m/s, hits the adaptive team (robustness/gust, Ch. 4.1) and the consensus team
(thesis/4.2.5 with the same gust, Ch. 4.2); peak (t >= 12 s) and final (t = 30 s) velocity and
estimate errors against the amplitude. The sweep engine (issue 8) has not landed on this
branch, so this loops simulate() over the amplitudes (44 runs, about 20 s once compiled).

docs/img/robustness-scenarios.png: one panel per robustness scenario.

Then the tables of the section "Levant's differentiator for f_i'" (robustness/differentiator):
the open-loop estimate error against L and the step, and the closed loop against L and the
force noise (``python tools/robustness_figure.py --levant`` prints only these).
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import cooplift as cl  # noqa: E402

AMPLITUDES = np.arange(0.0, 10.5, 1.0)
GUST = {"start": 12.0, "duration": 2.0}
LAWS = {"adaptive (4.1)": "robustness/gust", "consensus (4.16)": "thesis/4.2.5"}
AXES = {"lateral (y)": 1, "vertical (z)": 2}


def gust_errors(name, axis, amplitude):
    """Peak and final velocity error |x_i' - v^d| (max over agents), and estimate error:
    |sum M_hat - M_c| for the adaptive law, max |M_hat_i - M_c/N| for consensus (m/s, kg)."""
    A = [0.0, 0.0, 0.0]
    A[axis] = amplitude
    r = cl.simulate(cl.variant(cl.load_scenario(name), {"wind": {"gust": {**GUST, "amplitude": A}}}))
    assert r.ok, r.meta["status"]["message"]
    xi = np.linalg.norm(r["xi"], axis=-1).max(axis=1)
    M, Mc = r["M_hat"], r.meta["scenario"]["payload"]["mass"]
    est = (np.abs(M.sum(axis=1) - Mc) if "adaptive" in r.meta["scenario"]["control"]["law"]
           else np.abs(M - Mc / M.shape[1]).max(axis=1))
    hit = r.t >= GUST["start"]
    return xi[hit].max(), xi[-1], est[hit].max(), est[-1]


def gust_figure(path="docs/img/robustness-gust.png"):
    fig, axs = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    print("| law | gust | A (m/s) | peak |xi| (m/s) | final |xi| (m/s) | peak est. err (kg) |"
          " final est. err (kg) |")
    print("|---|---|---|---|---|---|---|")
    for col, (axis_name, axis) in enumerate(AXES.items()):
        for law, name in LAWS.items():
            E = np.array([gust_errors(name, axis, A) for A in AMPLITUDES])
            for row, (k_peak, what) in enumerate(((0, "velocity error |x_i' - v^d| (m/s)"),
                                                   (2, "estimate error (kg)"))):
                ax = axs[row, col]
                line, = ax.plot(AMPLITUDES, E[:, k_peak], "o-", label=f"{law}: peak")
                ax.plot(AMPLITUDES, E[:, k_peak + 1], "s--", color=line.get_color(),
                        label=f"{law}: final (t = 30 s)")
                ax.set_ylabel(what)
                ax.grid(alpha=0.3)
            for A, e in zip(AMPLITUDES, E):
                if A in (0.0, 2.0, 4.0, 6.0, 10.0):
                    print(f"| {law} | {axis_name} | {A:g} | {e[0]:.4f} | {e[1]:.2e} | "
                          f"{e[2]:.4f} | {e[3]:.2e} |")
        axs[0, col].set_title(f"{axis_name} 1-cos gust, 2 s at t = 12 s")
        axs[1, col].set_xlabel("gust amplitude (m/s)")
    axs[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def scenarios_figure(path="docs/img/robustness-scenarios.png"):
    runs = {n: cl.simulate(cl.load_scenario(f"robustness/{n}")) for n in (
        "wind-constant", "gust", "turbulence", "noise", "limits", "thrust-loss", "link-drop",
        "detach", "differentiator")}
    fig, axs = plt.subplots(3, 3, figsize=(13, 10))
    axs = axs.ravel()

    def xi_norm(ax, r, title):
        ax.plot(r.t, np.linalg.norm(r["xi"], axis=-1))
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("|x_i' - v^d| (m/s)")

    def estimates(ax, r, title):
        ax.plot(r.t, r["M_hat"])
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("M_hat_i (kg)")

    xi_norm(axs[0], runs["wind-constant"], "3 m/s cross wind: bias drag / sum(Gamma)")
    xi_norm(axs[1], runs["gust"], "4 m/s lateral gust at 12 s")
    axs[2].plot(runs["turbulence"].t, runs["turbulence"]["wind"])
    axs[2].set_title("Dryden turbulence (seed 0): wind w(t)", fontsize=9)
    axs[2].set_ylabel("w (m/s)")
    estimates(axs[3], runs["noise"], "0.02 m/s, 0.05 N sensor noise at 200 Hz")
    axs[4].plot(runs["limits"].t, runs["limits"]["thrust"])
    axs[4].axhline(16.0, color="k", lw=0.8, ls=":")
    axs[4].set_title("16 N thrust limit: agent 2 saturates", fontsize=9)
    axs[4].set_ylabel("thrust (N)")
    estimates(axs[5], runs["thrust-loss"], "agent 1 loses 30 % thrust at 10 s")
    estimates(axs[6], runs["link-drop"], "link 1-2 drops at 2 s (graph disconnects)")
    d = runs["detach"]
    axs[7].plot(d.t, d["v_c"] - d["v_d"][:, 0])
    axs[7].set_title("agent 3 detaches at 10 s: payload velocity error", fontsize=9)
    axs[7].set_ylabel("v_c - v^d (m/s)")
    r = runs["differentiator"]
    k = (r.t >= 0.0) & (r.t <= 3.0)
    axs[8].plot(r.t[k], r["f_rate"][k, 0, 2], label="exact f_1z'")
    axs[8].plot(r.t[k], r["f_rate_est"][k, 0, 2], "--", label="Levant estimate")
    axs[8].set_title("Levant differentiator in the geometric loop", fontsize=9)
    axs[8].set_ylabel("N/s")
    axs[8].legend(fontsize=8)
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def levant_tables():
    """robustness/differentiator (3.2.3 team, 20 s): max |f_i' estimate - f_i'| over every
    agent and axis, after 5 s / after 10 s, with the estimate not fed back (use = "exact");
    then the loop closed on it (use = "levant"): |xi| (max over agents) at 20 s and the f_x
    amplitude (half peak-to-peak, both agents) after 15 s, against L and force noise."""
    base = cl.load_scenario("robustness/differentiator")
    print("\n| L (N/s^2) | dt 2 ms | dt 0.5 ms |\n|---|---|---|")
    for L in (500.0, 5e3, 5e4):
        cells = []
        for dt in (0.002, 0.0005):
            r = cl.simulate(cl.variant(base, {"sensing.differentiator.use": "exact",
                                              "sensing.differentiator.lipschitz": L,
                                              "simulation.dt": dt}))
            e = np.abs(r["f_rate_est"] - r["f_rate"])
            cells.append(f"{e[r.t >= 5].max():.2g} / {e[r.t >= 10].max():.2g}")
        print(f"| {L:g} | " + " | ".join(cells) + " N/s |")
    print("\n| L (N/s^2) | force noise (N) | max |xi| at 20 s (m/s) | max |xi| after 15 s "
          "| f_x amplitude after 15 s (N) |\n|---|---|---|---|---|")
    for L, noise in ((500.0, 0.0), (5e4, 0.0), (5e4, 0.001), (5e4, 0.01), (5e4, 0.05)):
        r = cl.simulate(cl.variant(base, {"sensing.differentiator.lipschitz": L,
                                          "sensing.force_noise": noise}))
        xi = np.linalg.norm(r["xi"], axis=-1).max(axis=1)
        late = r.t >= 15.0
        print(f"| {L:g} | {noise:g} | {xi[-1]:.2g} | {xi[late].max():.2g} "
              f"| {0.5 * np.ptp(r['f'][late, :, 0], axis=0).max():.2g} |")


if __name__ == "__main__":
    import sys

    if "--levant" not in sys.argv:
        gust_figure()
        scenarios_figure()
    levant_tables()
