#!/usr/bin/env python3
"""Figures of every job kind's result, drawn by `ase-client plot` and by
`--plot`, checked as files: PNGs with their signature and size, PDFs, and
SVGs that parse and name their curves; the failure paths with their
messages; and the human output of every kind (the answer first, at most 100
columns). Usage: plot_test.py ASE_CLIENT SOURCE_DIR"""
import copy
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

client, src = sys.argv[1], sys.argv[2]
tmp = tempfile.mkdtemp(prefix="ase-plot-")
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(*args, env=None, expect=0):
    p = subprocess.run([client, *args], capture_output=True, text=True, cwd=tmp, env=env)
    if p.returncode != expect:
        raise SystemExit(f"{' '.join(args)}: exit {p.returncode}, expected {expect}\n{p.stdout}\n{p.stderr}")
    return p


def doc_of(*args):
    return json.loads(run("--embedded", "--json", *args).stdout)


def save(name, doc):
    path = os.path.join(tmp, name)
    with open(path, "w") as f:
        json.dump(doc, f)
    return path


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", head[16:24])


def svg_text_and_curves(path):
    root = ET.parse(path).getroot()
    ns = "{http://www.w3.org/2000/svg}"
    texts = ["".join(t.itertext()).strip() for t in root.iter(ns + "text")]
    # A drawn curve: a path with many line segments.
    curves = sum(1 for p in root.iter(ns + "path") if p.get("d", "").count("L") >= 10)
    return " | ".join(t for t in texts if t), curves


run("generate", "goland", "-o", "goland.json")
run("generate", "goland", "--modes", "5", "--lags", "2", "--form", "nasa", "-o", "plant.json")
run("generate", "fe-wing", "--elements", "30", "-o", "fw.json")
run("generate", "goland", "--mach", "0.5", "-o", "goland-m05.json")
h3 = os.path.join(src, "examples", "hammerand3.json")
docs = {
    "reduce": doc_of("reduce", "goland.json", "--order", "10"),
    "reduce-lowrank": doc_of("reduce", "fw.json", "--order", "6", "--path", "lowrank"),
    "sweep": doc_of("sweep", h3, "--points", "7"),
    "sweep-lowrank": doc_of("sweep", "fw.json", "--points", "3", "--path", "lowrank"),
    "analyze": doc_of("analyze", "goland.json", "--sweep", "V", "--from", "60", "--to", "200", "--points", "15"),
    "synthesize": doc_of("synthesize", "plant.json", "--order", "4", "--ru", "0,1e-5"),
    "study": doc_of("study", "goland.json", "--speeds", "60:200:6", "--do", "reduce", "--order", "10"),
    "study-analyze": doc_of("study", "goland.json", "--speeds", "60:200:15", "--do", "analyze",
                            "--mach-models", "goland-m05.json", "--mach", "0,0.5", "--order", "10"),
    "study-mach": doc_of("study", "goland.json", "--speeds", "60:200:6", "--order", "10",
                         "--mach-models", "goland-m05.json", "--mach", "0,0.5"),
}
panels = {
    "reduce": ["hsv", "magnitude", "phase"],
    "reduce-lowrank": ["hsv", "magnitude", "phase"],
    "sweep": ["conditioning", "errors"],
    "sweep-lowrank": ["iterations", "residuals"],
    "analyze": ["damping", "frequency", "root-locus"],
    "synthesize": ["nyquist", "cost", "gain-margins", "phase-margins", "control", "surface", "rate", "sensor"],
    "study": ["hsv", "errors", "flutter-mode"],
    "study-analyze": ["boundary", "vg-M0", "vg-M0.5"],
    "study-mach": ["hsv-M0", "errors-M0", "flutter-mode-M0", "hsv-M0.5", "errors-M0.5", "flutter-mode-M0.5"],
}
# What each figure must name (legends, titles, axes), and at least how many
# curves it draws.
names = {
    "reduce": (["goland", "kept (10)", "truncated (10)", "full (20 states)", "reduced (10)", "bound 2", "phase"], 4),
    "reduce-lowrank": (["kept (6)", "reduced (6)", "bound 2", "full ("], 4),
    "sweep": (["hammerand3", "recommended", "(controllability)", "(displacement output)"], 2),
    "sweep-lowrank": (["ADI iterations", "controllability", "observability", "recommended"], 2),
    "analyze": (["goland", "flutter V =", "mode 1", "mode 2", "V-g diagram", "V-f diagram", "airspeed V (m/s)"], 8),
    "synthesize": (["critical point -1", "lqg (25)", "reoptimized (4)", "J / J", "flap rate", "time t (s)"], 12),
    # (gnuplot's enhanced text: σ_{r+1} is drawn as σ, then r+1 lowered)
    "study": (["envelope study, 6 points", "σr+1 (first truncated)", "cubic interpolation, at the midpoints",
               "each point's own truncation", "ζ, cubic interpolant", "flutter, family"], 8),
    "study-analyze": (["flutter boundary over 2 Mach models (2 with flutter", "V-g diagram at M = 0.5: flutter at V",
                       "Mach number M", "flutter frequency (Hz, right axis)",
                       "Vf of the reduced family (order 10, cubic interpolant)"], 3),
    "study-mach": (["envelope study over 2 Mach numbers, 12 points, order 10",
                    "relative H-infinity errors over the envelope at M = 0.5", "the family (aligned local truncations), at the points",
                    "flutter, family"], 16),
}
for kind, doc in docs.items():
    path = save(kind + ".json", doc)
    listed = run("plot", path, "--list-panels").stdout.split()
    check(listed == panels[kind], f"{kind}: panels {listed}")
    run("plot", path, "-o", kind + ".png")
    size = png_size(os.path.join(tmp, kind + ".png"))
    bytes_ = os.path.getsize(os.path.join(tmp, kind + ".png"))
    check(size is not None and size[0] >= 1000 and size[1] >= 400 and bytes_ > 30000,
          f"{kind}: PNG {size} of {bytes_} bytes")
    run("plot", path, "-o", kind + ".svg")
    text, curves = svg_text_and_curves(os.path.join(tmp, kind + ".svg"))
    missing = [n for n in names[kind][0] if n not in text]
    check(not missing, f"{kind}: SVG names {names[kind][0]}" + (f"; missing {missing} in: {text[:400]}" if missing else ""))
    check(curves >= names[kind][1], f"{kind}: SVG draws {curves} curves (>= {names[kind][1]})")
    check("no " not in text.split(" | ")[0] and "no frequency samples" not in text and "no tracked" not in text,
          f"{kind}: no placeholder panel")

# The study's figure draws sigma_1 .. sigma_{r+1} of every point (11 HSV
# curves at order 10), the six error series and the mode panel's four.
run("plot", os.path.join(tmp, "study.json"), "-o", "st.png", "--script", "st.gp")
with open(os.path.join(tmp, "st.gp")) as f:
    script = f.read()
hsv_part = script.split("# panel: hsv")[1].split("# panel: errors")[0]
check(hsv_part.count("$d") == 11, f"study: {hsv_part.count('$d')} HSV curves (11)")
err_part = script.split("# panel: errors")[1].split("# panel: flutter-mode")[0]
check(err_part.count("$d") >= 6, f"study: {err_part.count('$d')} error curves (>= 6)")

# PDF, one panel alone, and the editable script.
run("plot", save("reduce.json", docs["reduce"]), "-o", "reduce.pdf")
with open(os.path.join(tmp, "reduce.pdf"), "rb") as f:
    pdf = f.read()
check(pdf.startswith(b"%PDF-") and b"%%EOF" in pdf[-64:] and len(pdf) > 10000, f"reduce: PDF of {len(pdf)} bytes")
run("plot", os.path.join(tmp, "reduce.json"), "--panel", "hsv", "-o", "hsv.svg")
text, _ = svg_text_and_curves(os.path.join(tmp, "hsv.svg"))
check("Hankel singular values" in text and "frequency response" not in text, "--panel hsv draws that panel alone")
run("plot", os.path.join(tmp, "analyze.json"), "-o", "a.png", "--script", "a.gp")
os.remove(os.path.join(tmp, "a.png"))
subprocess.run(["gnuplot", "a.gp"], check=True, cwd=tmp)
check(png_size(os.path.join(tmp, "a.png")) is not None, "the --script file redraws the figure with gnuplot alone")

# --plot on a job and on `result`, and a reduced model file (reduce -o).
p = run("--embedded", "reduce", h3, "--order", "2", "--alpha", "1000", "--plot", "job.svg", "-o", "red.json")
check("wrote job.svg (hsv, magnitude, phase)" in p.stdout, "reduce --plot reports the figure")
text, _ = svg_text_and_curves(os.path.join(tmp, "job.svg"))
check("kept (2)" in text, "reduce --plot draws the job's result")
run("plot", "red.json", "-o", "red.png")
check(png_size(os.path.join(tmp, "red.png")) is not None, "a reduced model file (reduce -o .json) plots")
p = run("--embedded", "--json", "sweep", h3, "--points", "3", "--plot", "s.png")
check(json.loads(p.stdout)["job"] == "sweep" and "wrote s.png" in p.stderr, "--json keeps stdout a document")

# A document without the frequency samples (an older server) still draws,
# with the panel saying why it is empty.
old = copy.deepcopy(docs["reduce"])
del old["frequency_response"]
run("plot", save("old.json", old), "-o", "old.svg")
text, _ = svg_text_and_curves(os.path.join(tmp, "old.svg"))
check("no frequency samples in this document" in text and "kept (10)" in text, "missing samples: placeholder panel")

# Failure paths: each a clear message, no figure left behind.
p = run("plot", os.path.join(tmp, "reduce.json"), "-o", "x.txt", expect=2)
check("'.txt'" in p.stderr or "extension 'txt'" in p.stderr, "unknown extension named: " + p.stderr.strip()[:160])
p = run("plot", os.path.join(tmp, "reduce.json"), "--panel", "nyquist", "-o", "x.png", expect=1)
check("no panel 'nyquist'" in p.stderr and "hsv, magnitude, phase" in p.stderr, "unknown panel lists the panels")
p = run("plot", h3, "-o", "x.png", expect=1)
check("neither a result document" in p.stderr, "a model file is not a result: " + p.stderr.strip()[:160])
broken = copy.deepcopy(docs["reduce"])
del broken["hsv"]
p = run("plot", save("broken.json", broken), "-o", "x.png", expect=1)
check("lacks 'hsv'" in p.stderr, "a reduce document without hsv is refused naming it")
bad = copy.deepcopy(docs["reduce"])
bad["job"] = "shrink"
p = run("plot", save("bad.json", bad), "-o", "x.png", expect=1)
check("unknown job kind 'shrink'" in p.stderr, "unknown kind named")
with open(os.path.join(tmp, "garbage.json"), "w") as f:
    f.write("{not json")
p = run("plot", "garbage.json", "-o", "x.png", expect=1)
check("is not JSON" in p.stderr, "malformed JSON named")
env = dict(os.environ, ASE_GNUPLOT="/nonexistent/gnuplot")
p = run("plot", os.path.join(tmp, "reduce.json"), "-o", "y.png", env=env, expect=1)
check("gnuplot-nox" in p.stderr and not os.path.exists(os.path.join(tmp, "y.png")), "missing gnuplot names the package")
p = run("--embedded", "reduce", h3, "--order", "2", "--plot", "fig.bmp", expect=2)
check("fig.bmp" in p.stderr, "--plot checks the extension before the job runs")

# The human output of every kind: the answer on the first line, 100 columns.
human = {
    "reduced ": ["reduce", "goland.json", "--order", "10"],
    "reduced  ": ["reduce", "fw.json", "--order", "6", "--path", "lowrank"],
    "recommended alpha": ["sweep", h3, "--points", "5"],
    "recommended alpha ": ["sweep", "fw.json", "--points", "3", "--path", "lowrank"],
    "flutter ": ["analyze", "goland.json", "--sweep", "V", "--from", "60", "--to", "200", "--points", "9"],
    "best ": ["synthesize", "plant.json", "--order", "4", "--ru", "0,1e-5"],
}
for first, args in human.items():
    lines = run("--embedded", *args).stdout.splitlines()
    wide = [l for l in lines if len(l) > 100]
    check(lines and lines[0].startswith(first.strip()) and not wide,
          f"{args[0]} {args[1]}: answer first ({lines[0][:60] if lines else ''!r}), "
          f"{len(wide)} lines over 100 columns" + (f": {wide[0][:80]!r}" if wide else ""))

# --help shows defaults: captured for numbers, named for parsed choices.
helps = {"reduce": ["(default sqrt)", "(default hammarling)", "=1e-10", "auto (by an alpha sweep; default 1)"],
         "synthesize": ["(default bfgs)"], "sweep": ["(default projection)"], "jobs": ["--watch", "--all"]}
for cmd, needles in helps.items():
    text = run(cmd, "--help").stdout
    missing = [n for n in needles if n not in text]
    check(not missing, f"{cmd} --help shows {needles}" + (f"; missing {missing}" if missing else ""))

if failures:
    print(f"{len(failures)} failure(s)")
    sys.exit(1)
shutil.rmtree(tmp)
print("all plot checks passed")
