#!/usr/bin/env python3
"""The sparse path against M-M.E.S.S. 3.0 on the NICONET rail models, in one run.

For each model, alternating, `repeats` times: this project's low-rank balanced
truncation (build/tests/sparse_benchmark: LR-ADI with the default projection
shifts, square-root BT, order 20, ADI tolerance 1e-10 on the relative
residual 2-norm) and M-M.E.S.S.'s (../shared/peers/mmess-rail/mess_bt_rail.m:
mess_lradi with projection shifts and mess_square_root_method, the same order,
tolerance and norm). Both time the Gramians and the truncation without reading
the model; the table has the medians. Peak RSS is that of the whole process
(VmHWM of the project's child process, GNU time's maximum resident set size
for Octave, which includes the interpreter). Prints a Markdown table.

  tests/bench/mess_compare.py [--repeats N] [model ...]     (default rail_1357 rail_5177)
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
PEER = os.path.abspath(os.path.join(ROOT, "..", "shared", "peers", "mmess-rail"))


def peak_rss_run(cmd):
    """Runs cmd under GNU time; returns (stdout, peak RSS in MiB)."""
    with tempfile.NamedTemporaryFile("r") as t:
        out = subprocess.run(["/usr/bin/time", "-f", "%M", "-o", t.name] + cmd, check=True, capture_output=True,
                             text=True).stdout
        return out, int(t.read().split()[-1]) / 1024.0


def run_project(model):
    out = subprocess.run([os.path.join(ROOT, "build", "tests", "sparse_benchmark"), "--no-dense", model],
                         check=True, capture_output=True, text=True).stdout
    row = [l for l in out.splitlines() if l.startswith(model + " ")]
    if not row:
        raise SystemExit(f"sparse_benchmark printed no row for {model}:\n{out}")
    f = row[0].split()
    # name n it c/o rank c/o residual c/o LUs load_s reduce_s VmHWM sigma_1 bound dense_s
    it_c, it_o = f[2].split("/")
    return {"it": (int(it_c), int(it_o)), "time": float(f[7]), "rss": float(f[8]), "sigma1": float(f[9])}


def run_mess(model, outdir):
    out, rss = peak_rss_run(["octave", "--no-gui", "--norc", "--quiet", "--eval",
                             f"addpath('{PEER}'); mess_bt_rail('{model}', 20, 1e-10, 2, '{outdir}')"])
    it = [int(x) for x in re.findall(r"iterations (\d+)", out)]
    total = float(re.search(r"Gramians\+BT total \(tic/toc\): ([0-9.]+) s", out).group(1))
    hsv1 = float(re.search(r"hsv\(1:5\) ([0-9.eE+-]+)", out).group(1))
    return {"it": tuple(it[:2]), "time": total, "rss": rss, "sigma1": hsv1}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("models", nargs="*", default=["rail_1357", "rail_5177"])
    a = ap.parse_args()
    rows = []
    _, octave_rss = peak_rss_run(["octave", "--no-gui", "--norc", "--quiet", "--eval", "x = 1;"])
    with tempfile.TemporaryDirectory() as tmp:
        for model in a.models:
            mine, peer = [], []
            for _ in range(a.repeats):
                mine.append(run_project(model))
                peer.append(run_mess(model, tmp))
            t_mine = statistics.median(r["time"] for r in mine)
            t_peer = statistics.median(r["time"] for r in peer)
            rss_mine = max(r["rss"] for r in mine)
            rss_peer = max(r["rss"] for r in peer)
            rel = abs(mine[0]["sigma1"] - peer[0]["sigma1"]) / peer[0]["sigma1"]
            rows.append((model, mine[0]["it"], peer[0]["it"], t_mine, t_peer, rss_mine, rss_peer, rel))
    print("| model | ADI iterations c / o (this / M-M.E.S.S.) | low-rank BT | M-M.E.S.S. | M-M.E.S.S. / this | "
          f"peak RSS: this / M-M.E.S.S. (Octave alone: {octave_rss:.0f} MiB, subtracted) | relative sigma_1 difference |")
    print("|---|---|---:|---:|---:|---|---:|")
    for model, it, pit, tm, tp, rm, rp, rel in rows:
        print(f"| {model} | {it[0]} / {it[1]} against {pit[0]} / {pit[1]} | {tm:.2f} s | {tp:.2f} s | "
              f"{tp / tm:.2f}x | {rm:.0f} / {rp - octave_rss:.0f} MiB | {rel:.1e} |")


if __name__ == "__main__":
    sys.exit(main())
