"""t_br over a k-epsilon field: a synthetic mixing layer's RANS k and epsilon on a grid, the
G-TAB time to breakup in every cell (paper section 4), and a matplotlib figure.

    python python/examples/plot_t_br.py [OUT.png]
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
import numpy as np  # noqa: E402

import gtab  # noqa: E402

# A plane mixing layer in air: k and epsilon peak on the centreline y = 0 and spread with x.
x, y = np.meshgrid(np.linspace(0.05, 0.5, 200), np.linspace(-0.1, 0.1, 120))
width = 0.02 + 0.15 * x
k = 5.0 * np.exp(-((y / width) ** 2)) + 0.05  # m^2/s^2
epsilon = 0.09**0.75 * k**1.5 / (0.1 * width)  # m^2/s^3: C_mu^(3/4) k^(3/2) / l, l = 0.1 width

b = gtab.predict_batch(k=k, epsilon=epsilon, hamaker=8e-19, aggregate_diameter=400e-6)
t_br = b["t_br"].reshape(k.shape)
t_br_ms = np.where(np.isfinite(t_br), t_br * 1e3, np.nan)  # no breakup: left blank

fig, ax = plt.subplots(figsize=(7, 3.5))
mesh = ax.pcolormesh(x, y, t_br_ms, shading="auto", cmap="viridis", norm=LogNorm())
ax.contour(x, y, b["regime"].reshape(k.shape), levels=[0.5, 1.5], colors="w", linewidths=0.8)
fig.colorbar(mesh, ax=ax, label="t_br (ms); blank: no breakup")
ax.set_xlabel("x (m)")
ax.set_ylabel("y (m)")
ax.set_title("G-TAB time to breakup, D = 400 um, A = 8e-19 J")
fig.tight_layout()
out = sys.argv[1] if len(sys.argv) > 1 else "t_br.png"
fig.savefig(out, dpi=120)
print(f"wrote {out}: {np.isfinite(t_br).mean():.0%} of cells break up")
