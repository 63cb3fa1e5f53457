#!/usr/bin/env python3
"""Reproduce the thesis's figures of Ch. 4, and two of shapes without axial symmetry (`make gallery`).

Usage: gallery.py [--bin PELLICLE] [-o docs/gallery] [--work DIR]

Writes to the output folder (default docs/gallery):
  * fig4.1.png: the four moduli sets (B1, B2, T) = (100, 1, 1), (1, 100, 1),
    (1, 2, 1), (1, 1, 100) (rows) under the families a-d of MODEL.md §6
    (columns; scenes configs/thesis/fig4.1-FAMILY-SET.toml): in each cell the
    lowest minimum that `pellicle relax` reaches from compressed, twist:±1 and
    twist:±2 (a certified minimum, exit status 0), coloured by the energy
    density, titled with its energy and end rotation;
  * fig4.2-radius-SET.png and fig4.2-compress-SET.png for SET = 100-1-1 and
    1-2-1: the kinematics sequences of Fig. 4.2, `pellicle continue` of
    configs/thesis/radius-SET.toml in boundary.R_base to 3.0 and of
    compress-SET.toml in boundary.delta to 1.0, drawn by plot_branch.py (the
    snap-throughs as arrows and their barriers against the parameter);
  * fig4.3.png: Fig. 4.3's cones and flat annuli of the reduced model: the
    square-root shear gamma^2 = A (1 - v/L0) + B v/L0 of
    configs/thesis/cone-K.toml drawn from MODEL.md §4's closed form (top row),
    and the minimum `pellicle relax` finds with the same end values (bottom);
  * surface-bent.png: a shape without axial symmetry, the bent twisted
    minimum of configs/surface/bent.toml (`relax --guess twist:2`), drawn by
    plot_shape.py (the surface coloured by its density w(u, v), its rods);
  * band-symmetry.png: a band between shapes of different symmetry, drawn by
    plot_path.py: BAND's scene (a scene of configs/thesis/, no actuation
    around the cell) with `discretization.n_u` and a `[neb]` table added,
    from its axisymmetric twisted minimum (`relax` of the thesis scene
    itself, embedded by `neb --from`) to the buckled minimum without axial symmetry
    that `relax --guess mode:1:0.05` reaches on the 2-D scene (with its
    discretization error estimate), which is relaxed again with more points
    around the cell (its energy's error in n_u); the band runs without the
    estimate, with which it takes eight to nine times as long (docs/surface.md,
    Not yet). Every run must exit 0: at BAND's
    n_u the turn check resolves the buckled cell;
  * summary.txt: what each run printed that the README's paragraph quotes.

The binary is $PELLICLE_BIN or target/release/pellicle (not built here); its
runs go as many at once as the machine has cores. Exits
with status 1 and the binary's message if a run fails.
"""
import argparse
import concurrent.futures
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # file output only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pellicle  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plot_branch  # noqa: E402
import plot_path  # noqa: E402
import plot_shape  # noqa: E402
from pellicle_plot import density_norm, quad_surface, striped_surface  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
THESIS = REPO / "configs" / "thesis"
FAMILIES = {
    "a": "a: widen the base",
    "b": "b: compress from the top",
    "c": "c: compress top and base",
    "d": "d: widen both ends",
}
SETS = ["100-1-1", "1-100-1", "1-2-1", "1-1-100"]
GUESSES = ["compressed", "twist:1", "twist:-1", "twist:2", "twist:-2"]
SEQUENCES = [("radius", "boundary.R_base", "3.0"), ("compress", "boundary.delta", "1.0")]
CONES = [1, 2, 3]
MAX_ROWS = 80  # surface rows drawn per shape
SURFACE = REPO / "configs" / "surface" / "bent.toml"
# The band between shapes of different symmetry: the thesis scene, the points
# around the cell of its 2-D copy, the band's movable images and iteration cap,
# the axisymmetric start's guess and the 2-D end's; `finer_n_u`: the end relaxed
# again with that many points around the cell (its energy's error in n_u).
BAND = {"scene": THESIS / "fig4.1-c-1-1-100.toml", "n_u": 48, "images": 5, "max_iter": 2000,
        "start": "twist:1", "end": "mode:1:0.05", "finer_n_u": 64}


def run(binary, *args):
    """Runs the binary; returns the completed process."""
    return subprocess.run([str(binary), *map(str, args)], cwd=REPO, capture_output=True, text=True)


def lowest_minima_runs(start, scenes, work):
    """Starts the relaxations of each of `scenes` from GUESSES: a list of
    (scene, shape file, guess, future of the completed process)."""
    runs = []
    for scene in scenes:
        for i, guess in enumerate(GUESSES):
            out = work / f"{scene.stem}-{i}.h5"
            runs.append((scene, out, guess, start("relax", scene, "--guess", guess, "-o", out, "--no-estimate")))
    return runs


def lowest_minima(runs):
    """For each scene of `runs` (from lowest_minima_runs), the lowest certified
    minimum `relax` reached from GUESSES (the first of equal energies, to
    1e-9, in the order of GUESSES): a dict from the scene to (energy, shape
    file, guess)."""
    best = {}
    for scene, out, guess, ran in runs:
        if ran.result().returncode != 0:
            continue
        e = pellicle.open_shape(out).attrs["energy"]
        if scene not in best or e < best[scene][0] - 1e-9 * abs(best[scene][0]):
            best[scene] = (e, out, guess)
    for scene, _, _, _ in runs:
        if scene not in best:
            sys.exit(f"gallery.py: error: no guess relaxes to a minimum in {scene}")
    return best


def draw_shape(ax, shape):
    """The surface of the shape (pellicle.Shape) coloured by its energy density."""
    x = pellicle.surface(shape)
    w = shape.samples["energy_density"].values
    step = max(1, len(w) // MAX_ROWS)
    x, w = x[::step], w[::step]
    striped_surface(ax, x, w, density_norm(w.min(), w.max()))
    span = np.ptp(x.reshape(-1, 3), axis=0)
    ax.set_box_aspect(tuple(np.maximum(span, 1e-9)))
    ax.set_axis_off()


def fig41_runs(start, work):
    return lowest_minima_runs(start, [THESIS / f"fig4.1-{fam}-{s}.toml" for s in SETS for fam in FAMILIES], work)


def fig41(runs, out, summary):
    fig = plt.figure(figsize=(13, 15))
    best = lowest_minima(runs)
    for row, s in enumerate(SETS):
        for col, fam in enumerate(FAMILIES):
            e, path, guess = best[THESIS / f"fig4.1-{fam}-{s}.toml"]
            ax = fig.add_subplot(len(SETS), len(FAMILIES), row * len(FAMILIES) + col + 1, projection="3d")
            shape = pellicle.open_shape(path)
            draw_shape(ax, shape)
            psi = float(shape.samples["psi"][-1])
            ax.set_title(f"{FAMILIES[fam] if row == 0 else ''}\n(B1, B2, T) = ({s.replace('-', ', ')})\n"
                         f"E = {e:.5g}, psi(L0) = {psi:+.3f}", fontsize=8)
            summary.append(f"fig4.1 {fam} {s}: E = {e:.10g}, psi(L0) = {psi:+.6f} (from {guess})")
    fig.suptitle("Thesis Fig. 4.1: the lowest minimum relax reaches, per moduli set (rows) and family (columns)")
    fig.tight_layout()
    fig.savefig(out / "fig4.1.png", dpi=80)
    plt.close(fig)


def fig42_runs(start, work):
    """Starts the continuations: a list of (name, set, branch file, future)."""
    runs = []
    for name, key, to in SEQUENCES:
        for s in ["100-1-1", "1-2-1"]:
            branch = work / f"{name}-{s}.h5"
            runs.append((name, s, branch, start("continue", THESIS / f"{name}-{s}.toml", "--param", key,
                                                "--to", to, "-o", branch)))
    return runs


def fig42(runs, out, summary):
    for name, s, branch, ran in runs:
        r = ran.result()
        if r.returncode != 0:
            sys.exit(f"gallery.py: error: continue {name}-{s}: {r.stderr}")
        summary.extend(f"fig4.2 {name} {s}: {line}" for line in r.stdout.splitlines()
                       if "bifurcation" in line or "snap-through" in line)
        plot_branch.main([str(branch), "-o", str(out / f"fig4.2-{name}-{s}.png")])
        plt.close("all")


def cone_surface(a, b, r0, l0, n_v=121, n_u=49):
    """The surface `[v, u, xyz]` of the square-root shear gamma^2 = a(1 - v/l0) +
    b v/l0 by MODEL.md §4: r = R0 sqrt(1 + g^2), psi' = g/(R0 (1 + g^2)),
    z' = sqrt((1 - (R0 g g')^2)/(1 + g^2)), with g g' = (b - a)/(2 l0)."""
    v = np.linspace(0.0, l0, n_v)
    g2 = a * (1 - v / l0) + b * v / l0
    c = (b - a) / (2 * l0)
    g = np.sqrt(g2)
    r = r0 * np.sqrt(1 + g2)
    dpsi = g / (r0 * (1 + g2))
    dz = np.sqrt(np.maximum(1 - (r0 * c) ** 2, 0) / (1 + g2))
    cumulative = lambda d: np.concatenate([[0.0], np.cumsum(0.5 * (d[1:] + d[:-1]) * np.diff(v))])  # noqa: E731
    psi, z = cumulative(dpsi), cumulative(dz)
    theta = np.linspace(0, 2 * np.pi, n_u)[None, :] + psi[:, None]
    x = np.stack([r[:, None] * np.cos(theta), r[:, None] * np.sin(theta), np.repeat(z[:, None], n_u, 1)], -1)
    return x, c


def fig43_runs(start, work):
    """Starts the cones' relaxations: a list of (shape file, future)."""
    shapes = [work / f"cone-{cone}.h5" for cone in CONES]
    return [(shape, start("relax", THESIS / f"cone-{cone}.toml", "-o", shape, "--no-estimate"))
            for cone, shape in zip(CONES, shapes)]


def fig43(runs, out, summary):
    fig = plt.figure(figsize=(13, 9))
    for k, cone in enumerate(CONES):
        scene = THESIS / f"cone-{cone}.toml"
        text = scene.read_text()
        value = lambda name: float(next(l.split("=")[1] for l in text.splitlines() if l.startswith(f"{name} =")))  # noqa: E731,E741
        a, b, r0, l0 = value("A"), value("B"), value("R0"), value("L0")
        x, c = cone_surface(a, b, r0, l0)
        ax = fig.add_subplot(2, len(CONES), k + 1, projection="3d")
        faces = np.full(x.shape[:2] + (4,), (0.55, 0.7, 0.9, 1.0))
        faces[:, ::4, :3] *= 0.45
        quad_surface(ax, x, faces)
        ax.set_box_aspect(tuple(np.maximum(np.ptp(x.reshape(-1, 3), axis=0), 1e-9)))
        ax.set_axis_off()
        ax.set_title(f"square-root shear A = {a}, B = {b}\nR0 gamma gamma' = {r0 * c:.4g} (closed form)", fontsize=9)
        shape, r = runs[k][0], runs[k][1].result()
        if r.returncode != 0:
            sys.exit(f"gallery.py: error: relax {scene}: {r.stderr}")
        ax = fig.add_subplot(2, len(CONES), len(CONES) + k + 1, projection="3d")
        minimum = pellicle.open_shape(shape)
        draw_shape(ax, minimum)
        e = minimum.attrs["energy"]
        ax.set_title(f"its minimum with the same ends: E = {e:.6g}", fontsize=9)
        summary.append(f"fig4.3 cone-{cone}: A = {a}, B = {b}, R0 c = {r0 * c:.6g}; relaxed E = {e:.10g}")
    fig.suptitle("Thesis Fig. 4.3: cones and flat annuli of the reduced model (top) and the energy's minima (bottom)")
    fig.tight_layout()
    fig.savefig(out / "fig4.3.png", dpi=80)
    plt.close(fig)


def surface_runs(start, work):
    """Starts the relaxation of the bent cell: (shape file, future)."""
    shape = work / "surface-bent.h5"
    return shape, start("relax", SURFACE, "--guess", "twist:2", "-o", shape)


def printed(stdout, prefixes):
    """The lines of `stdout` that start with one of `prefixes` (stripped), a
    wall time at the end (`; 0.68 s`) left off: the summary holds numbers that
    do not change from run to run."""
    return [re.sub(r"; [0-9.]+ s$", "", line.strip()) for line in stdout.splitlines()
            if line.strip().startswith(tuple(prefixes))]


def surface_figure(runs, out, summary):
    shape, ran = runs
    r = ran.result()
    if r.returncode != 0:
        sys.exit(f"gallery.py: error: relax {SURFACE} --guess twist:2: {r.stderr}")
    summary.extend(f"surface bent: {line}" for line in printed(r.stdout, ["Newton:", "total", "around the cell",
                                                                        "finer rule"]))
    plot_shape.main([str(shape), "-o", str(out / "surface-bent.png")])
    plt.close("all")


def band_scene(work, n_u):
    """BAND's scene with `discretization.n_u = n_u`, smaller samples and a
    `[neb]` table: a 2-D scene of the band (a file in `work`)."""
    text = BAND["scene"].read_text()
    for old, new in [("\nq = 4\n", f"\nq = 4\nn_u = {n_u}\n"),
                     ("\nsamples_v = 201\n", "\nsamples_v = 101\n"),
                     ("\nsamples_u = 65\n", "\nsamples_u = 33\n")]:
        if old not in text:
            sys.exit(f"gallery.py: error: {BAND['scene']} has no line {old.strip()!r}")
        text = text.replace(old, new)
    name = f"{BAND['scene'].stem}-n_u-{n_u}"
    text = text.replace(f'name = "{BAND["scene"].stem}"', f'name = "{name}"')
    text += f"\n[neb]\nimages = {BAND['images']}\nmax_iter = {BAND['max_iter']}\n"
    scene = work / f"{name}.toml"
    scene.write_text(text)
    return scene


def band_job(binary, work):
    """The band's runs, one after the other: the axisymmetric start on the
    thesis scene, the 2-D end on the 2-D scene, the band between them, and the
    end again on the scene with BAND["finer_n_u"] points around the cell. The
    band file and a list of (what, completed process) up to the first that
    fails."""
    scene, finer = band_scene(work, BAND["n_u"]), band_scene(work, BAND["finer_n_u"])
    start, end, band = work / "band-start.h5", work / "band-end.h5", work / "band-symmetry.h5"
    runs = [
        (f"relax {BAND['scene'].name} --guess {BAND['start']}",
         ("relax", BAND["scene"], "--guess", BAND["start"], "-o", start, "--no-estimate")),
        (f"relax {scene.name} --guess {BAND['end']}", ("relax", scene, "--guess", BAND["end"], "-o", end)),
        (f"neb {scene.name} --from {start.name} --to {end.name} --no-estimate",
         ("neb", scene, "--from", start, "--to", end, "-o", band, "--no-estimate")),
        (f"relax {finer.name} --guess {BAND['end']} --no-estimate",
         ("relax", finer, "--guess", BAND["end"], "-o", work / "band-end-finer.h5", "--no-estimate")),
    ]
    done = []
    for what, args in runs:
        done.append((what, run(binary, *args)))
        if done[-1][1].returncode != 0:
            break
    return band, done


def band_figure(ran, out, summary):
    band, done = ran.result()
    for what, r in done:
        if r.returncode != 0:
            sys.exit(f"gallery.py: error: {what} (exit {r.returncode}): {r.stdout[-2000:]}{r.stderr}")
    (_, start), (_, end), (_, neb), (_, finer) = done
    summary.extend(f"band start: {line}" for line in printed(start.stdout, ["total", "non-axisymmetric modes"]))
    summary.extend(f"band end: {line}" for line in printed(end.stdout, ["total", "around the cell", "finer rule",
                                                                          "turned half", "discretization error"]))
    # the endpoints' files by their names, not the (temporary) folder's
    summary.extend(f"band: {line.replace(str(band.parent) + os.sep, '')}" for line in printed(neb.stdout, [
        "scene", "endpoints:", "band:", "saddle refinement", "highest image", "barriers:", "saddle check",
        "the path passes", "minimum ", "saddle ", "around the cell", "finer rule", "turned half"]))
    summary.extend(f"band end, n_u = {BAND['finer_n_u']}: {line}"
                   for line in printed(finer.stdout, ["total", "around the cell", "turned half"]))
    plot_path.main([str(band), "-o", str(out / "band-symmetry.png")])
    plt.close("all")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default_bin = os.environ.get("PELLICLE_BIN", str(REPO / "target" / "release" / "pellicle"))
    parser.add_argument("--bin", default=default_bin)
    parser.add_argument("-o", "--output", default=str(REPO / "docs" / "gallery"))
    parser.add_argument("--work", help="folder for the runs' files (default: a temporary one)")
    args = parser.parse_args(argv)
    binary = Path(args.bin)
    if not binary.is_file():
        sys.exit(f"gallery.py: error: no pellicle binary at {binary} (build it, or set --bin)")
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(args.work) if args.work else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        summary = []
        # every run starts at once (as many at a time as the machine has
        # cores); the figures are drawn as their runs end
        with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            start = lambda *a: pool.submit(run, binary, *a)  # noqa: E731
            band = pool.submit(band_job, binary, work)  # the longest: first
            runs = (fig41_runs(start, work), fig42_runs(start, work), fig43_runs(start, work),
                    surface_runs(start, work))
            fig41(runs[0], out, summary)
            fig42(runs[1], out, summary)
            fig43(runs[2], out, summary)
            surface_figure(runs[3], out, summary)
            band_figure(band, out, summary)
    (out / "summary.txt").write_text("\n".join(summary) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
