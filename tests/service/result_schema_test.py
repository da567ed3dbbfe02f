#!/usr/bin/env python3
"""Every job kind's result document, produced by ase-client, validates
against idl/result-schema.json, and documents broken on purpose do not
(the schema can fail). Usage: result_schema_test.py ASE_CLIENT SOURCE_DIR"""
import copy
import json
import os
import subprocess
import sys
import tempfile

import jsonschema

client, src = sys.argv[1], sys.argv[2]
schema = json.load(open(os.path.join(src, "idl", "result-schema.json")))
jsonschema.Draft202012Validator.check_schema(schema)
validator = jsonschema.Draft202012Validator(schema)
tmp = tempfile.mkdtemp(prefix="ase-schema-")


def run(*args):
    out = subprocess.run([client, *args], check=True, capture_output=True, text=True, cwd=tmp).stdout
    return json.loads(out) if out.strip().startswith("{") else None


run("generate", "goland", "-o", "goland.json")
run("generate", "goland", "--modes", "5", "--lags", "2", "--form", "nasa", "-o", "plant.json")
run("--json", "generate", "fe-wing", "--elements", "30", "-o", "fw.json")
h3 = os.path.join(src, "examples", "hammerand3.json")
docs = {
    "reduce (dense)": run("--embedded", "--json", "reduce", h3, "--order", "2", "--alpha", "1000"),
    "reduce (band)": run("--embedded", "--json", "reduce", "goland.json", "--order", "8", "--band", "0:150"),
    "reduce (low-rank)": run("--embedded", "--json", "reduce", "fw.json", "--order", "6", "--path", "lowrank"),
    "reduce (low-rank band)": run("--embedded", "--json", "reduce", "fw.json", "--order", "6", "--path", "lowrank",
                                  "--band", "0:60"),
    "sweep (dense)": run("--embedded", "--json", "sweep", h3, "--points", "5"),
    "sweep (low-rank)": run("--embedded", "--json", "sweep", "fw.json", "--points", "3", "--path", "lowrank"),
    "analyze": run("--embedded", "--json", "analyze", "goland.json", "--sweep", "V", "--from", "60", "--to", "200",
                   "--points", "8"),
    "synthesize": run("--embedded", "--json", "synthesize", "plant.json", "--order", "4", "--ru", "0,1e-5"),
    "study": run("--embedded", "--json", "study", "goland.json", "--speeds", "60:120:4", "--order", "8"),
}
failures = 0
for name, doc in docs.items():
    # The kind's own layout first (readable errors), then the whole schema.
    kind = {"synthesize": "synthesize"}.get(doc.get("job"), doc.get("job"))
    sub = jsonschema.Draft202012Validator(schema["$defs"].get(kind, {"not": {}}))
    errors = list(sub.iter_errors(doc)) or list(validator.iter_errors(doc))
    if errors:
        failures += 1
        print(f"FAIL {name}: {errors[0].message[:300]} at {list(errors[0].absolute_path)}")
    else:
        print(f"ok   {name}: {doc['job']} document with {len(doc)} fields")

# Broken documents must be refused: the schema is not vacuous.
broken = []
d = copy.deepcopy(docs["reduce (dense)"]); del d["hsv"]; broken.append(("reduce without hsv", d))
d = copy.deepcopy(docs["reduce (dense)"]); d["order"] = "two"; broken.append(("reduce order as text", d))
d = copy.deepcopy(docs["reduce (dense)"]); d["order"] = 0; broken.append(("reduce order 0", d))
d = copy.deepcopy(docs["sweep (dense)"]); d["points"] = []; broken.append(("sweep with no points", d))
d = copy.deepcopy(docs["analyze"]); d["sweep"]["variable"] = "M"; broken.append(("analyze variable M", d))
d = copy.deepcopy(docs["synthesize"]); d["designs"][0]["closed_loop_stable"] = "yes"; broken.append(("synthesize stable as text", d))
d = copy.deepcopy(docs["reduce (dense)"]); d["job"] = "shrink"; broken.append(("unknown job kind", d))
d = copy.deepcopy(docs["study"]); d["grid"] = d["grid"][:2]; broken.append(("study on two points", d))
for name, doc in broken:
    if validator.is_valid(doc):
        failures += 1
        print(f"FAIL {name}: accepted by the schema")
    else:
        print(f"ok   {name}: refused")
sys.exit(1 if failures else 0)
