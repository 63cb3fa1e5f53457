#!/usr/bin/env python3
"""Plot the end layer of nearly inextensible shapes (MODEL.md §4, issue 11).

Usage: plot_end_layer.py SHAPE.h5 [SHAPE.h5 ...] [--end base|top] [-o OUT.png]

For each full-model shape file (`pellicle relax`, best with `--adapt` so that
the layer is resolved) it evaluates the stored B-spline fields r, psi, z on a
logarithmic grid of the distance d to the chosen end (1e-6 L0 ... L0/2), from
the coefficients and knots, and draws

  * the meridian slope r'(v) against d, and
  * the stretching energy density K_rod/2 (lambda_rod - 1)^2 +
    K_con/2 (lambda_con - 1)^2 against d (energy per unit reference area),

one line per file, labelled with its K_rod and coefficient count. It prints
r'(end) and the fraction of the stretching energy within 0.05 of the end for
each file. Exits with status 1 and a message if a file is not a full-model
pellicle shape file.
"""
import argparse
import sys
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # file output only, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pellicle  # noqa: E402
from pellicle_plot import load  # noqa: E402


def derivative_coefficients(t, c, p):
    """Knots and coefficients of the derivative of the degree-p spline (t, c)."""
    d = np.array([p * (c[i + 1] - c[i]) / (t[i + p + 1] - t[i + 1]) for i in range(len(c) - 1)])
    return t[1:-1], d


def evaluate(t, c, p, x):
    """Values at x of the clamped degree-p spline with knots t and coefficients c
    (Cox-de Boor on the p + 1 basis functions of each point's span)."""
    n = len(c)
    out = np.empty(len(x))
    for j, v in enumerate(x):
        s = min(max(np.searchsorted(t, v, side="right") - 1, p), n - 1)
        b = np.zeros(p + 1)
        b[0] = 1.0
        left = np.zeros(p + 1)
        right = np.zeros(p + 1)
        for k in range(1, p + 1):
            left[k] = v - t[s + 1 - k]
            right[k] = t[s + k] - v
            saved = 0.0
            for r in range(k):
                tmp = b[r] / (right[r + 1] + left[k - r])
                b[r] = saved + right[r + 1] * tmp
                saved = left[k - r] * tmp
            b[k] = saved
        out[j] = b @ c[s - p : s + 1]
    return out


def fields(shape, v):
    """r, r', psi', z' of the shape (pellicle.Shape) at the parameters v."""
    t = shape.spline["knots"].values
    p = int(shape.spline.attrs["degree"])
    out = {}
    for name in ("r", "psi", "z"):
        c = shape.coefficients[name].values
        if name == "r":
            out["r"] = evaluate(t, c, p, v)
        td, cd = derivative_coefficients(t, c, p)
        out["d" + name] = evaluate(td, cd, p - 1, v)
    return out


def stretching_density(y, r0, k_rod, k_con):
    """K_rod/2 (lambda_rod - 1)^2 + K_con/2 (lambda_con - 1)^2 (MODEL.md §2-3)."""
    r, dr, dpsi, dz = y["r"], y["dr"], y["dpsi"], y["dz"]
    g = dr**2 + (r * dpsi) ** 2 + dz**2
    e, fm = (r / r0) ** 2, r**2 * dpsi / r0
    lam_rod = np.sqrt(g)
    lam_con = np.sqrt(e * g - fm**2) / lam_rod
    return 0.5 * k_rod * (lam_rod - 1.0) ** 2 + 0.5 * k_con * (lam_con - 1.0) ** 2


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("shapes", nargs="+", type=Path)
    ap.add_argument("--end", choices=["base", "top"], default="base")
    ap.add_argument("-o", "--output", type=Path, default=Path("end-layer.png"))
    args = ap.parse_args()
    fig, (ax_slope, ax_w) = plt.subplots(1, 2, figsize=(11, 4.2))
    for path in args.shapes:
        shape = load(pellicle.open_shape, path, "plot_end_layer.py")
        if shape.attrs["model"] != "full":
            sys.exit(f"plot_end_layer.py: {path}: a reduced-model shape has no stretching (no end layer)")
        scene = tomllib.loads(shape.attrs["scene"])
        r0, l0 = scene["geometry"]["R0"], scene["geometry"]["L0"]
        k_rod, k_con = scene["moduli"]["K_rod"], scene["moduli"]["K_con"]
        d = np.concatenate([[0.0], np.logspace(-6, np.log10(0.5), 300)]) * l0
        v = d if args.end == "base" else l0 - d
        y = fields(shape, v)
        w = stretching_density(y, r0, k_rod, k_con)
        # share of the stretching energy within 0.05 of the end (trapezoid on a fine grid)
        whole = np.linspace(0.0, l0, 4001)
        ww = stretching_density(fields(shape, whole), r0, k_rod, k_con)
        near = whole <= 0.05 if args.end == "base" else whole >= l0 - 0.05
        total = np.trapezoid(ww, whole)
        share = np.trapezoid(np.where(near, ww, 0.0), whole) / total if total > 0 else 0.0
        n = len(shape.coefficients["r"])
        label = f"K = {k_rod:.0e}, n = {n}"
        print(f"{path}: {label}: r'({args.end}) = {y['dr'][0]:.6f}, stretching energy within 0.05 of the {args.end}: {100 * share:.1f} %")
        ax_slope.semilogx(d[1:], y["dr"][1:], label=label)
        ax_w.loglog(d[1:], np.maximum(w[1:], 1e-300), label=label)
    ax_slope.set_xlabel(f"distance to the {args.end}, |v - v_end|")
    ax_slope.set_ylabel("r'(v)")
    ax_slope.set_title("meridian slope")
    ax_w.set_xlabel(f"distance to the {args.end}, |v - v_end|")
    ax_w.set_ylabel("stretching energy density")
    ax_w.set_title("K_rod/2 (λ_rod − 1)² + K_con/2 (λ_con − 1)²")
    for ax in (ax_slope, ax_w):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.output, dpi=120)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
