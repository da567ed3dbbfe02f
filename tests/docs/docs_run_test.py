#!/usr/bin/env python3
"""The documentation's runnable examples run as written.

    docs_run_test.py BUILD_DIR

docs_commands_test.py checks that every command the pages show exists with
the options it uses; this one runs the blocks a page marks with the HTML
comment `<!-- docs-run -->` on the line before the fence (invisible on
GitHub), as a reader would type them: every line, with its `\\`
continuations, in order, from a scratch copy of the repository's layout.

The scratch directory S/main holds `build` and `deploy` (links to this tree)
and S/shared links ../shared, so `build/ase-client` and
`../shared/data/...` resolve as in the repository root. The files a block
names as the reader's own are made there first (FIXTURES: `model.mat` is the
NICONET building model, linked from ../shared/data, never copied).

A line that starts a server (`build/asered ...` without --help, "serves
until Ctrl-C") is started in the background and stopped (SIGTERM, by its
pid) when the page is done. Every other line must exit 0 within its time.
DDS stays on loopback: FASTRTPS_DEFAULT_PROFILES_FILE is the loopback
profile (deploy/fastdds-loopback.xml), and the pages' domains (README: 5)
are used by no other test.

The blocks with commands that are not marked are printed as "not run":
they address other machines (a LAN or discovery-server profile, whose
traffic must not leave this machine in a test), /etc or a keystore, or take
minutes (a 10^5-state wing); docs_commands_test.py checks their options
(docs/development.md, "Documentation tests").
"""

import os
import pathlib
import re
import shlex
import signal
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared"
MARK = "<!-- docs-run -->"
FIXTURES = {"model.mat": SHARED / "data" / "niconet" / "building.mat"}
LINE_TIMEOUT = 300


def blocks(page):
    """(line number, [command lines]) of every marked block of `page`."""
    lines = page.read_text().splitlines()
    out = []
    i = 0
    while i < len(lines):
        if lines[i].strip() == MARK:
            j = i + 1
            if j >= len(lines) or not lines[j].lstrip().startswith("```"):
                sys.exit(f"FAIL: {page.name}:{i + 1}: {MARK} is not followed by a fenced block")
            start = j + 1
            k = start
            commands, current = [], ""
            while k < len(lines) and not lines[k].lstrip().startswith("```"):
                text = lines[k]
                if text.rstrip().endswith("\\"):
                    current += text.rstrip()[:-1] + " "
                else:
                    current += text
                    if current.strip():
                        commands.append((k + 1, current.strip()))
                    current = ""
                k += 1
            out.append((start, commands))
            i = k
        i += 1
    return out


def unmarked(page):
    """Line numbers of fenced blocks with an ase-client or asered command and no mark."""
    lines = page.read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        if re.match(r"^\s*```", lines[i]):
            marked = i > 0 and lines[i - 1].strip() == MARK
            k = i + 1
            has_command = False
            while k < len(lines) and not re.match(r"^\s*```", lines[k]):
                has_command |= bool(re.match(r"^\s*(\S*/)?(ase-client|asered)\s", lines[k]))
                k += 1
            if has_command and not marked:
                out.append(i + 1)
            i = k
        i += 1
    return out


def is_server(command):
    words = shlex.split(command, comments=True)
    return bool(words) and words[0].endswith("asered") and "--help" not in words


def run_page(page, scratch, env):
    marked = blocks(page)
    if not marked:
        return 0, 0
    failures = 0
    ran = 0
    servers = []
    try:
        for _, commands in marked:
            for line, command in commands:
                where = f"{page.relative_to(ROOT)}:{line}"
                if is_server(command):
                    log = open(scratch / f"server-{line}.log", "w")
                    words = shlex.split(command, comments=True)
                    servers.append((subprocess.Popen(words, cwd=scratch, env=env, stdout=log,
                                                     stderr=subprocess.STDOUT), log, where))
                    print(f"{where}: started {' '.join(words)}")
                    continue
                t0 = time.monotonic()
                try:
                    r = subprocess.run(["bash", "-c", command], cwd=scratch, env=env, stdout=subprocess.PIPE,
                                       stderr=subprocess.STDOUT, universal_newlines=True, timeout=LINE_TIMEOUT)
                    code, output = r.returncode, r.stdout
                except subprocess.TimeoutExpired as e:
                    code, output = "timeout", (e.stdout or "") if isinstance(e.stdout, str) else ""
                ran += 1
                took = time.monotonic() - t0
                if code != 0:
                    failures += 1
                    print(f"FAIL: {where}: `{command}` exited {code} after {took:.1f} s:\n{output}")
                else:
                    print(f"{where}: ok in {took:.1f} s: {command}")
    finally:
        for p, log, where in servers:
            if p.poll() is not None:
                failures += 1
                print(f"FAIL: {where}: the server exited early ({p.returncode}); its log:\n"
                      f"{(scratch / pathlib.Path(log.name).name).read_text()}")
            else:
                p.send_signal(signal.SIGTERM)
                try:
                    p.wait(timeout=60)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
            log.close()
    return ran, failures


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    build = pathlib.Path(sys.argv[1]).resolve()
    for name, source in FIXTURES.items():
        if not source.exists():
            sys.exit(f"FAIL: reference data missing: {source} (for {name})")
    env = dict(os.environ)
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(ROOT / "deploy" / "fastdds-loopback.xml")
    pages = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
    total_ran = total_failed = 0
    with tempfile.TemporaryDirectory(prefix="ase-docs-run-") as tmp:
        for page in pages:
            # A fresh scratch tree per page: a page's examples do not see
            # another's files.
            base = pathlib.Path(tempfile.mkdtemp(dir=tmp))
            scratch = base / "main"
            scratch.mkdir()
            (scratch / "build").symlink_to(build)
            (scratch / "deploy").symlink_to(ROOT / "deploy")
            (base / "shared").symlink_to(SHARED)
            for name, source in FIXTURES.items():
                (scratch / name).symlink_to(source)
            ran, failed = run_page(page, scratch, env)
            for line in unmarked(page):
                print(f"{page.relative_to(ROOT)}:{line}: not run (options checked by docs_commands)")
            total_ran += ran
            total_failed += failed
    if total_ran == 0:
        sys.exit("FAIL: no marked block found (the pages lost their <!-- docs-run --> marks?)")
    print(f"{total_ran} documented commands run, {total_failed} failed")
    sys.exit(1 if total_failed else 0)


if __name__ == "__main__":
    main()
