"""Whole-process benchmark of `pellicle` jobs: each variant run in turn
(interleaved, so that a change of the machine's load falls on all of them),
`--runs` times after one warm-up run each; prints per variant the median and
the quartiles of the wall time and the median CPU time (user + system of the
process), with the machine's `lscpu` model name.

A variant is `NAME=SCENE[:THREADS][@KEY=VALUE,...][%VAR=VALUE,...]`: the job
`pellicle neb SCENE` on `THREADS` threads (RAYON_NUM_THREADS; default 2),
with the scene's keys `KEY` set to `VALUE` (a copy of the scene is written
next to the output; `KEY` is `table.key`, replaced where the table has it or
appended to the table) and the environment's `VAR` set to `VALUE` (e.g.
`%PELLICLE_PORTABLE=1`: the portable copies of the loops also compiled for
AVX2). Example (the stability check's cost on the default job):

    python scripts/bench_job.py on=configs/default.toml \\
        off=configs/default.toml@stability.modes=0 --runs 21

`--command` runs another command than `neb` on each variant's scene, its
own arguments after it (quoted as one), e.g. the 2-D relaxation at
n_u = 16, n_v = 32:

    python scripts/bench_job.py r=configs/surface/bent.toml@discretization.n=32 \\
        --command "relax --guess twist:2" --runs 11

The binary is $PELLICLE_BIN (default target/release/pellicle), or a
variant's own `%PELLICLE_BIN=PATH`: two builds compared run by run, e.g.

    python scripts/bench_job.py old=configs/default.toml%PELLICLE_BIN=/tmp/old \
        new=configs/default.toml --runs 31
"""
import argparse
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def machine() -> str:
    """`lscpu`'s model name and CPU family: a VM's model name can stay the
    same on hosts of different speed, its family tells them apart."""
    out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    found = re.search(r"Model name:\s*(.+)", out)
    family = re.search(r"CPU family:\s*(.+)", out)
    name = found.group(1).strip() if found else "unknown"
    return f"{name} (CPU family {family.group(1).strip()})" if family else name


def with_keys(text: str, keys: dict[str, str]) -> str:
    """The scene text with each `table.key` set to its value."""
    for dotted, value in keys.items():
        table, key = dotted.rsplit(".", 1)
        header = f"[{table}]"
        line = re.compile(rf"^{re.escape(key)}\s*=.*$", re.M)
        if header in text:
            head, _, rest = text.partition(header)
            body, sep, tail = rest.partition("\n[")
            body = line.sub(f"{key} = {value}", body) if line.search(body) else f"{body.rstrip()}\n{key} = {value}\n"
            text = head + header + body + (sep + tail if sep else "")
        else:
            text += f"\n{header}\n{key} = {value}\n"
    return text


def variant(spec: str, workdir: Path) -> tuple[str, Path, str, dict[str, str]]:
    name, _, rest = spec.partition("=")
    rest, _, env = rest.partition("%")
    scene, _, keys = rest.partition("@")
    scene, _, threads = scene.partition(":")
    path = Path(scene)
    if keys:
        pairs = dict(k.split("=", 1) for k in keys.split(","))
        path = workdir / f"{name}.toml"
        path.write_text(with_keys((REPO / scene).read_text(), pairs))
    environment = dict(e.split("=", 1) for e in env.split(",")) if env else {}
    return name, path, threads or "2", environment


def run(binary: str, command: list[str], scene: Path, threads: str, env: dict[str, str],
        out: Path) -> tuple[float, float]:
    """One run of `binary COMMAND[0] SCENE COMMAND[1:] -o OUT` on `threads`
    threads with the variables `env` set: its wall and CPU times (s)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run([binary, command[0], str(scene), *command[1:], "-o", str(out)], cwd=REPO,
                          capture_output=True, env={**os.environ, **env, "RAYON_NUM_THREADS": threads})
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 2, 3):
        sys.exit(f"{scene}: exit {done.returncode}\n{done.stderr.decode()}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("variants", nargs="+")
    parser.add_argument("--runs", type=int, default=21)
    parser.add_argument("--command", default="neb", help="the command and its arguments (default: neb)")
    args = parser.parse_args()
    command = args.command.split()
    binary = os.environ.get("PELLICLE_BIN", str(REPO / "target" / "release" / "pellicle"))
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        variants = [variant(v, work) for v in args.variants]
        times = {name: [] for name, _, _, _ in variants}
        for k in range(args.runs + 1):
            for name, scene, threads, env in variants:
                t = run(env.get("PELLICLE_BIN", binary), command, scene, threads, env, work / f"{name}.h5")
                if k > 0:
                    times[name].append(t)
    print(f"machine: {machine()}, {os.cpu_count()} CPUs; `{args.command}`, {args.runs} runs each, interleaved")
    print(f"{'variant':12} {'wall median':>12} {'quartiles':>19} {'CPU median':>11}")
    for name, rows in times.items():
        wall = sorted(w for w, _ in rows)
        q = statistics.quantiles(wall, n=4)
        cpu = statistics.median(c for _, c in rows)
        print(f"{name:12} {statistics.median(wall) * 1e3:9.1f} ms {q[0] * 1e3:8.1f}–{q[2] * 1e3:5.1f} ms {cpu * 1e3:8.1f} ms")


if __name__ == "__main__":
    main()
