"""Reduce a NICONET benchmark model through asered and plot what was kept.

    python3 examples/python/reduce_niconet.py [MODEL.mat] [--order R] [--domain N | --embedded] [-o FIG.png]

Notebook-style: each step is a few lines. Without --domain it runs the
server inside this process (asered.Client(embedded=True)); with --domain N it
uses the asered servers of DDS domain N. Needs python3-matplotlib for the
figure (the numbers are printed without it).
"""

import argparse
import os

import numpy as np

import asered

here = os.path.dirname(os.path.abspath(__file__))
p = argparse.ArgumentParser()
p.add_argument("model", nargs="?", default=os.path.join(here, "..", "..", "..", "shared", "data", "niconet",
                                                        "CDplayer.mat"))
p.add_argument("--order", type=int, default=12)
p.add_argument("--domain", type=int)
p.add_argument("--embedded", action="store_true")
p.add_argument("-o", "--out", default="reduce_niconet.png")
args = p.parse_args()

# 1. A client: a server in this process, or the servers of a domain.
client = asered.Client(embedded=True) if args.domain is None else asered.Client(args.domain)

# 2. The reduction, with the job's progress on the terminal.
job = client.submit("reduce", args.model, order=args.order)
while True:
    try:
        r = job.result(timeout=1)
        break
    except TimeoutError:
        fraction, stage = job.progress
        print(f"  {100 * fraction:3.0f}% {stage}")

# 3. What came back: the reduced model (NumPy), the HSVs, the bound, the
#    certified H-infinity error, the whole document as a dict.
Ar, Br, Cr, Dr = r.reduced
print(f"{os.path.basename(args.model)}: {len(r.hsv)} -> {Ar.shape[0]} states on {r.server_id}")
print(f"  bound 2 sum(tail HSV) = {r.error_bound:.6g}")
if r.hinf_error:
    print(f"  ||G - G_r||inf in [{r.hinf_error['lower']:.6g}, {r.hinf_error['upper']:.6g}]"
          if "lower" in r.hinf_error else f"  hinf_error: {r.hinf_error}")
print(f"  job took {r.document['timings']['job_s']:.3f} s")

# 4. The figure: the HSVs and the order kept.
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("(no matplotlib: apt install python3-matplotlib for the figure)")
else:
    fig, ax = plt.subplots(figsize=(6, 3.5))
    k = np.arange(1, len(r.hsv) + 1)
    ax.semilogy(k, r.hsv / r.hsv[0], "o", ms=3, label="Hankel singular values / sigma_1")
    ax.axvline(args.order + 0.5, color="k", lw=0.8, ls="--", label=f"order {args.order}")
    ax.set_xlabel("k")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"  figure: {args.out}")
