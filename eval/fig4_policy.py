"""Paper Fig. 4: the learned GP's predicted human acceleration (mean +- std) for each intention,
varying one input while the others are fixed, on the shipped models (models/<scenario>.gp.npz).

Run from the checkout: ``/work/venv/bin/python eval/fig4_policy.py`` -> eval/fig4_policy.png.
The panels: (a) intersection against the human's distance to the crossing, both cars converging
(d_R = 12 m, v_H = 7 m/s, v_R = 3 m/s); (b) intersection against the robot's speed (d_H = d_R = 12 m);
(c) lane-merge against the human's distance (d_R = 12 m); (d) lane-switch against the gap between
the cars (d_R = 20 m). History: nobody changed speed (zeros). The conservative human should slow
down where a collision is near, the aggressive one keep going.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from sumo_ipl.human.gp import load_gp

ROOT = Path(__file__).resolve().parent.parent
PANELS = [  # (scenario, title, x label, x values, input builder)
    ("intersection", "(a) intersection", "d_H [m]", np.linspace(0, 40, 81), lambda x: [x, 12.0, 7.0, 3.0]),
    ("intersection", "(b) intersection", "v_R [m/s]", np.linspace(0, 8, 81), lambda x: [12.0, 12.0, 7.0, x]),
    ("lane_merge", "(c) lane-merge", "d_H [m]", np.linspace(0, 40, 81), lambda x: [x, 12.0, 7.0, 3.0]),
    ("lane_switch", "(d) lane-switch", "d_H - d_R [m]", np.linspace(-10, 30, 81), lambda x: [20.0 + x, 20.0, 7.0, 5.0]),
]
COLOURS = {"aggressive": "tab:red", "conservative": "tab:green"}


def main() -> Path:
    fig, axes = plt.subplots(1, len(PANELS), figsize=(13, 3.2))
    for ax, (name, title, xlabel, xs, build) in zip(axes, PANELS):
        models, meta = load_gp(ROOT / "models" / f"{name}.gp.npz")
        k = int(meta["k"])
        X = np.array([build(x) + [0.0] * (2 * k) for x in xs])
        for intention, gp in models.items():
            mean, std = gp.predict(X)
            ax.plot(xs, mean, color=COLOURS[intention], label=intention)
            ax.fill_between(xs, mean - std, mean + std, color=COLOURS[intention], alpha=0.15)
        ax.axhline(0.0, color="grey", lw=0.5)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(xlabel)
    axes[0].set_ylabel("predicted a_H [m/s$^2$]")
    axes[0].legend(fontsize=8)
    fig.suptitle("GP predictions of the human's acceleration (synthetic SUMO demonstrations), mean +- std", fontsize=9)
    fig.tight_layout()
    out = ROOT / "eval" / "fig4_policy.png"
    fig.savefig(out, dpi=110, metadata={"Software": None})
    return out


if __name__ == "__main__":
    print(main())
