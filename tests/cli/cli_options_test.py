#!/usr/bin/env python3
"""Options that cannot apply are never dropped, extensions mean formats, and
`result` follows a running job.

Usage: cli_options_test.py ASERED ASE_CLIENT SOURCE_DIR   (domain 186, loopback)

1. `generate goland -o g.mat` writes a MATLAB file (not JSON text), says what
   it holds, and an ASE model written as .txt is refused naming the format.
2. `reduce --path lowrank` on a dense model runs the low-rank path and says
   so in the document (`path: lowrank`, `path_note`), with the same Hankel
   singular values as the dense path to 1e-6 of sigma_1 (8.9e-9 measured).
3. `result JOB --no-wait` on a running job prints its state and exits 3;
   `result JOB` waits for it (past --timeout) and prints the result.
6. Every job option that its path or the other options make moot is noted
   (the document's unused_options and stderr) or refused by name.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

ASERED, CLIENT, SRC = sys.argv[1:4]
DOMAIN = "186"
tmp = tempfile.mkdtemp(prefix="cli_options.")
failures = []


def fail(msg):
    failures.append(msg)
    print("FAIL:", msg)


def run(*args, timeout=120):
    return subprocess.run([CLIENT] + list(args), capture_output=True, text=True, timeout=timeout)


def options_that_cannot_apply():
    """6. Every job option that the path or the other options make moot, on
    a model where that is so: a note naming it (stderr and the document's
    unused_options) or a refusal naming it, never silence."""
    dense = os.path.join(SRC, "examples", "hammerand3.json")
    sparse = os.path.join(tmp, "fe.json")  # ase-sparse/1, 10 N + 9 states: the low-rank path
    run("generate", "fe-wing", "-o", sparse)
    # (command, model, options, "note" or the exit code, what stderr must name)
    cases = [
        ("reduce", dense, ["--order", "2", "--adi-tol", "1e-8"], "note", "--adi-tol"),
        ("reduce", dense, ["--order", "2", "--adi-shifts", "penzl"], "note", "--adi-shifts"),
        ("sweep", dense, ["--points", "3", "--adi-tol", "1e-8"], "note", "--adi-tol"),
        ("sweep", dense, ["--points", "3", "--adi-shifts", "penzl"], "note", "--adi-shifts"),
        ("reduce", sparse, ["--order", "6", "--lyapunov", "bartels-stewart"], "note", "--lyapunov"),
        ("reduce", sparse, ["--order", "6", "--marginal-tol", "1e-8"], "note", "--marginal-tol"),
        ("reduce", sparse, ["--order", "6", "--stability-boundary", "-0.001"], "note", "--stability-boundary"),
        ("sweep", sparse, ["--points", "2", "--lyapunov", "bartels-stewart"], "note", "--lyapunov"),
        ("sweep", sparse, ["--points", "2", "--no-sensitivity"], "note", "--no-sensitivity"),
        ("reduce", sparse, ["--order", "6", "--method", "eig"], 1, "square-root method only"),
        ("reduce", sparse, ["--hsv-tol", "1e-3", "--band", "1:10"], 1, "--band: give --order"),
        ("reduce", sparse, ["--order", "6", "--alpha", "auto"], 1, "auto alpha"),
        ("reduce", dense, ["--order", "2", "-o", os.path.join(tmp, "r.txt")], 2, "written as .json or .mat"),
        ("reduce", dense, ["--order", "2", "--plot", os.path.join(tmp, "r.txt")], 2, "--plot"),
        ("sweep", dense, ["--alpha", "0.5,1", "--points", "9"], 2, "--points"),
        ("sweep", dense, ["--alpha", "0.5,1", "--alpha-min", "0.1"], 2, "--alpha-min"),
        ("analyze", dense, ["--sweep", "V", "--from", "1", "--to", "2"], 1, "needs an ASE model"),
    ]
    goland = os.path.join(tmp, "g.json")
    run("generate", "goland", "--modes", "5", "--lags", "2", "--form", "nasa", "-o", goland)
    cases.append(("synthesize", goland, ["--order", "4", "--design-q", "8000", "--design-q-factor", "1.2"], 2,
                  "not both"))
    cases.append(("study", goland, ["--order", "4", "--speeds", "60:100:3", "--q", "1000:2000:3"], 2,
                  "exactly one of --speeds and --q"))
    quiet = 0
    for command, model, options, expect, name in cases:
        r = run("--embedded", "--json", command, model, *options, timeout=300)
        what = "%s %s %s" % (command, os.path.basename(model), " ".join(options))
        if expect == "note":
            try:
                unused = json.loads(r.stdout).get("unused_options", [])
            except ValueError:
                unused = []
            if r.returncode != 0 or not any(u.startswith(name) for u in unused) or \
                    ("note: " + name) not in r.stderr:
                fail("%s: no note naming %s (exit %d, unused_options %r, stderr %r)"
                     % (what, name, r.returncode, unused, r.stderr[-300:]))
        elif r.returncode != expect or name not in r.stderr:
            fail("%s: expected exit %d naming %r, got exit %d: %r" % (what, expect, name, r.returncode,
                                                                    r.stderr[-300:]))
        quiet += 1
    # And the same option on the path that uses it gets no note.
    r = run("--embedded", "--json", "reduce", sparse, "--order", "6", "--adi-tol", "1e-8")
    if r.returncode != 0 or "unused_options" in json.loads(r.stdout or "{}"):
        fail("reduce fe-wing --adi-tol on the low-rank path: exit %d, a note where it applies" % r.returncode)
    print("6. %d options that cannot apply: each noted or refused by name" % quiet)


def main():
    g = os.path.join(tmp, "g.mat")
    r = run("generate", "goland", "-o", g)
    head = open(g, "rb").read(19) if os.path.exists(g) else b""
    if r.returncode != 0 or head != b"MATLAB 5.0 MAT-file" or "holds the state space assembled" not in r.stderr:
        fail("generate -o .mat: exit %d, file starts %r, stderr %r" % (r.returncode, head, r.stderr[-200:]))
    r = run("generate", "goland", "-o", os.path.join(tmp, "g.txt"))
    if r.returncode == 0 or "is written as .json" not in (r.stderr + r.stdout):
        fail("generate -o .txt was not refused: %r" % r.stderr[-200:])

    dense = run("--embedded", "--json", "reduce", g, "--order", "6", "--alpha", "1")
    low = run("--embedded", "--json", "reduce", g, "--order", "6", "--alpha", "1", "--path", "lowrank")
    try:
        d, l = json.loads(dense.stdout), json.loads(low.stdout)
        if l.get("path") != "lowrank" or "run on the low-rank path as asked" not in l.get("path_note", ""):
            fail("--path lowrank on a dense model: path %r, note %r" % (l.get("path"), l.get("path_note")))
        hd, hl = d["hsv"], l["hsv"]
        # The ADI Gramians stop at a relative residual of 1e-10; measured here:
        # 8.9e-9 of sigma_1 (Goland wing, 20 states). 1e-6 leaves room for the
        # shift choice without hiding a wrong path.
        k = min(len(hd), len(hl), 6)
        err = max(abs(a - b) for a, b in zip(hd[:k], hl[:k])) / hd[0]
        if err > 1e-6:
            fail("low-rank HSVs differ from the dense ones by %.2e of sigma_1" % err)
        print("2. --path lowrank on a dense model: ran low-rank, HSVs within %.1e of sigma_1 of the dense path" % err)
    except (ValueError, KeyError) as e:
        fail("reduce --path lowrank: %r (%s)" % (e, low.stderr[-300:]))

    # --embedded keeps an OPENBLAS_NUM_THREADS the user set, as asered does
    # (common/core/blas_threads.h); without one it takes every core.
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    one = subprocess.run([CLIENT, "--embedded", "--json", "reduce", g, "--order", "6"], capture_output=True,
                         text=True, timeout=120, env=env)
    env.pop("OPENBLAS_NUM_THREADS")
    every = subprocess.run([CLIENT, "--embedded", "--json", "reduce", g, "--order", "6"], capture_output=True,
                           text=True, timeout=120, env=env)
    try:
        t1 = json.loads(one.stdout)["timings"]["blas"]["threads"]
        tn = json.loads(every.stdout)["timings"]["blas"]["threads"]
        if t1 != 1 or tn != os.cpu_count():
            fail("--embedded BLAS threads: %r with OPENBLAS_NUM_THREADS=1 (1), %r without (%d)" % (t1, tn, os.cpu_count()))
        print("7. --embedded BLAS threads: %d with OPENBLAS_NUM_THREADS=1, %d without" % (t1, tn))
    except (ValueError, KeyError) as e:
        fail("--embedded BLAS threads: %r (%s)" % (e, one.stderr[-300:]))

    options_that_cannot_apply()

    env = dict(os.environ)
    big = os.path.join(tmp, "big.json")
    subprocess.run([sys.executable, os.path.join(SRC, "tests", "service", "big_model.py"), big], check=True)
    server = subprocess.Popen([ASERED, "--domain", DOMAIN, "--workers", "1"], stderr=subprocess.DEVNULL, env=env)
    try:
        job = run("--domain", DOMAIN, "--detach", "sweep", big, "--points", "120").stdout.strip()
        time.sleep(1.0)
        nw = run("--domain", DOMAIN, "result", job, "--no-wait")
        if nw.returncode != 3 or job not in nw.stdout or "on " not in nw.stdout:
            fail("result --no-wait on a running job: exit %d %r" % (nw.returncode, nw.stdout + nw.stderr))
        # 4. An envelope study through the server: the family in one basis,
        # written as stacks; a .mat family is refused before anything is sent.
        gj = os.path.join(tmp, "g.json")
        run("generate", "goland", "-o", gj)
        fam = os.path.join(tmp, "family.json")
        st = run("--domain", DOMAIN, "study", gj, "--speeds", "60:200:15", "--order", "12", "-o", fam, timeout=300)
        try:
            f = json.load(open(fam))
            shape = (len(f["A"]), len(f["A"][0]), len(f["A"][0][0]))
            if st.returncode != 0 or shape != (15, 12, 12) or len(f["grid"]) != 15:
                fail("study through the server: exit %d, A stack %s" % (st.returncode, shape))
            else:
                print("4. study through the server: A stack %s written; %s" %
                      (shape, [l for l in st.stdout.splitlines() if l.startswith("flutter")]))
        except (OSError, ValueError, KeyError, IndexError) as e:
            fail("study through the server: %r; %s" % (e, st.stderr[-300:]))
        fmat = os.path.join(tmp, "family.mat")
        st = run("--domain", DOMAIN, "study", gj, "--speeds", "60:200:15", "--order", "12", "-o", fmat, timeout=300)
        head = open(fmat, "rb").read(19) if os.path.exists(fmat) else b""
        if st.returncode != 0 or head != b"MATLAB 5.0 MAT-file":
            fail("study -o family.mat: exit %d, file starts %r" % (st.returncode, head))
        bad = run("--domain", DOMAIN, "study", gj, "--speeds", "60:200:15", "--order", "12", "-o",
                  os.path.join(tmp, "family.txt"))
        if bad.returncode != 2 or "written as .json" not in bad.stderr:
            fail("study -o .txt: exit %d %r" % (bad.returncode, bad.stderr[-200:]))
        # 5. wait for several jobs: a line each, exit 0 only when all succeeded.
        quick = [run("--domain", DOMAIN, "--detach", "reduce", os.path.join(SRC, "examples", "hammerand3.json"),
                     "--order", str(k)).stdout.strip() for k in (1, 2)]
        wt = run("--domain", DOMAIN, "wait", *quick, timeout=300)
        lines = wt.stdout.strip().splitlines()
        if wt.returncode != 0 or len(lines) != 2 or not all("succeeded" in l for l in lines):
            fail("wait JOB JOB: exit %d %r" % (wt.returncode, wt.stdout + wt.stderr))
        wt = run("--domain", DOMAIN, "--timeout", "2", "wait", quick[0], "no-such-job", timeout=300)
        if wt.returncode != 1 or "no-such-job unknown" not in wt.stdout:
            fail("wait with an unknown job: exit %d %r" % (wt.returncode, wt.stdout))
        t0 = time.time()
        w = run("--domain", DOMAIN, "--timeout", "2", "--json", "result", job, timeout=300)
        took = time.time() - t0
        if w.returncode != 0 or json.loads(w.stdout or "{}").get("job") != "sweep":
            fail("result of a running job: exit %d after %.1f s: %r" % (w.returncode, took, w.stderr[-200:]))
        else:
            print("3. result --no-wait: %r (exit 3); result waited %.1f s (--timeout 2) for the sweep"
                  % (nw.stdout.strip(), took))
    finally:
        server.terminate()
        server.wait(timeout=30)
    print("cli_options: %d failures" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    try:
        rc = main()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    sys.exit(rc)
