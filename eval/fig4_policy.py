"""Paper Fig. 4: the learned GP's predicted human acceleration (mean +- std) for each intention,
varying one input while the others are fixed, on the shipped models (models/<scenario>.gp.npz).

Run from the checkout: ``.venv/bin/python eval/fig4_policy.py`` -> eval/fig4_policy.png.
The panels: (a) intersection against the human's distance to the crossing (d_R = 25 m, v_H = 5 m/s,
v_R = 3 m/s); (b) intersection against the robot's speed (d_H = 40 m, d_R = 25 m); (c) lane-merge
against the human's distance (d_R = 30 m, v_R = 3 m/s); (d) lane-switch against the gap between the
cars (d_R = 40 m, both at 4 m/s). Solid: right after a probe (the robot accelerated over the last
decision, a_R = +1 m/s^2); dashed: after waiting (a_R = -2 m/s^2); the human kept its speed before.
The mechanism the planner exploits: after a probe the conservative human slows down and the
aggressive one does not; after waiting both drive alike.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from sumo_ipl.intention.gp import load_gp

ROOT = Path(__file__).resolve().parent.parent
PANELS = [  # (scenario, title, x label, x values, input builder)
    ("intersection", "(a) intersection", "d_H [m]", np.linspace(5, 60, 81), lambda x: [x, 25.0, 5.0, 3.0]),
    ("intersection", "(b) intersection", "v_R [m/s]", np.linspace(0, 8, 81), lambda x: [40.0, 25.0, 5.0, x]),
    ("lane_merge", "(c) lane-merge", "d_H [m]", np.linspace(5, 60, 81), lambda x: [x, 30.0, 5.0, 3.0]),
    ("lane_switch", "(d) lane-switch", "d_H - d_R [m]", np.linspace(-10, 20, 81), lambda x: [40.0 + x, 40.0, 4.0, 4.0]),
]
COLOURS = {"aggressive": "tab:red", "conservative": "tab:green"}


def main() -> Path:
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    fig, axes = plt.subplots(1, len(PANELS), figsize=(13, 3.2))
    for ax, (name, title, xlabel, xs, build) in zip(axes, PANELS):
        models, meta = load_gp(ROOT / "models" / f"{name}.gp.npz")
        k = int(meta["k"])
        for a_r, style, what in ((1.0, "-", "after a probe"), (-2.0, "--", "after waiting")):
            hist = [0.0] * (2 * k - 2) + [a_r, 0.0] if k else []
            X = np.array([build(x) + hist for x in xs])
            for intention, gp in models.items():
                mean, std = gp.predict(X)
                ax.plot(xs, mean, style, color=COLOURS[intention], label=f"{intention}, {what}")
                if style == "-":
                    ax.fill_between(xs, mean - std, mean + std, color=COLOURS[intention], alpha=0.15)
        ax.axhline(0.0, color="grey", lw=0.5)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(xlabel)
    axes[0].set_ylabel("predicted a_H [m/s$^2$]")
    axes[0].legend(fontsize=7)
    fig.suptitle("GP predictions of the human's acceleration (synthetic SUMO demonstrations), mean +- std", fontsize=9)
    fig.tight_layout()
    out = ROOT / "eval" / "fig4_policy.png"
    fig.savefig(out, dpi=110, metadata={"Software": None})
    return out


if __name__ == "__main__":
    print(main())
