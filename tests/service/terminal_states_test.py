#!/usr/bin/env python3
"""Exactly one terminal state per job on the paths next to the crash path.

Usage: terminal_states_test.py ASERED ASE_CLIENT SOURCE_DIR

On domain 185 (loopback, the loopback profile), each case as processes:
  1. a second server on a locked --state-dir exits 2 at once, naming the
     directory and the holder's pid and id;
  2. SIGTERM with a running and five queued jobs: each ends once (CANCELLED,
     REJECTED), in the journal as the clients heard it, and a restart runs none;
  3. two servers: a killed server is noticed within its lease by a waiting
     --failover client (was 19.8-20.0 s with two servers);
  4. after that failover, the first server restarted on its journal runs
     neither its running nor its queued job (both finished on the second, their
     clients gone), and new processes read the second server's outcome;
  5. the disk fills while a job runs (a 8 MiB tmpfs in a private mount
     namespace): the job is not announced SUCCEEDED, the journal holds what the
     client heard, and a restart does not run it again;
  6. a 0-byte journal is refused, naming the file;
  7. a read-only state directory: the message says so and never suggests
     --reset-state;
  8. a published model survives a kill -9: the recovered job that names it
     succeeds.
Needs root (mounts); run by ctest.
"""
import ctypes
import json
import os
import shutil
import signal
import sqlite3
import subprocess
import atexit as _atexit

# The processes this test kills with SIGKILL leave their Fast DDS shared-memory
# segments (64 MiB each) in /dev/shm, which is RAM: removed at exit
# (`fastdds shm clean` removes only segments no live process holds).
_atexit.register(lambda: subprocess.run(["fastdds", "shm", "clean"], capture_output=True))
import sys
import tempfile
import threading
import time

DOMAIN = "185"
STATE = {0: "QUEUED", 1: "RUNNING", 2: "SUCCEEDED", 3: "FAILED", 4: "CANCELLED", 5: "REJECTED"}
TERMINAL = {"SUCCEEDED", "FAILED", "CANCELLED", "REJECTED"}

ASERED, CLIENT, SRC = sys.argv[1:4]
MODEL = os.path.join(SRC, "examples", "hammerand3.json")
tmp = tempfile.mkdtemp(prefix="terminal_states.")
started = []  # every Popen this script made, ended at exit
failures = []


def fail(msg, log=None):
    failures.append(msg)
    print("FAIL:", msg)
    if log and os.path.exists(log):
        print("".join(open(log, errors="replace").readlines()[-15:]))


def server(name, *extra, state=None, log=None):
    args = [ASERED, "--domain", DOMAIN, "--workers", "1"]
    if name:
        args += ["--id", name]
    if state:
        args += ["--state-dir", state]
    log = log or os.path.join(tmp, (name or "srv") + ".log")
    p = subprocess.Popen(args + list(extra), stdout=subprocess.DEVNULL, stderr=open(log, "ab"))
    p.log = log
    started.append(p)
    return p


def serving(p, timeout=20):
    end = time.time() + timeout
    while time.time() < end:
        if " serving on domain" in open(p.log, errors="replace").read():
            return True
        if p.poll() is not None:
            return False
        time.sleep(0.1)
    return False


def client(*args, who="analyst", timeout=60, check=False):
    r = subprocess.run([CLIENT, "--domain", DOMAIN, "--client-id", who] + list(args),
                       capture_output=True, text=True, timeout=timeout)
    if check and r.returncode != 0:
        fail("ase-client %s exited %d: %s" % (" ".join(args), r.returncode, r.stderr.strip()[-300:]))
    return r


def background(*args, who):
    """A waiting client whose stderr lines are kept with their arrival times."""
    out = os.path.join(tmp, who + ".out")  # a file: a full pipe would stall the client
    p = subprocess.Popen([CLIENT, "--domain", DOMAIN, "--client-id", who] + list(args),
                         stdout=open(out, "w"), stderr=subprocess.PIPE, text=True)
    p.out = out
    started.append(p)
    p.lines = []

    def read():
        buf = ""
        while True:
            ch = p.stderr.read(1)
            if not ch:
                break
            if ch in "\r\n":
                if buf:
                    p.lines.append((time.time(), buf))
                buf = ""
            else:
                buf += ch
    p.reader = threading.Thread(target=read, daemon=True)
    p.reader.start()
    return p


def wait_load(pattern_key, value, timeout=30):
    end = time.time() + timeout
    while time.time() < end:
        r = client("--json", "--timeout", "2", "servers")
        try:
            if any(s.get(pattern_key, -1) >= value for s in json.loads(r.stdout or "{}").get("servers", [])):
                return True
        except ValueError:
            pass
        time.sleep(0.25)
    return False


def journal_rows(state_dir):
    c = sqlite3.connect(os.path.join(state_dir, "asered.db"))
    rows = c.execute("SELECT job_id, client_id, state, handed_over_to FROM jobs").fetchall()
    c.close()
    return {(j, cl): (STATE[s], h) for j, cl, s, h in rows}


def stop(p, sig=signal.SIGTERM):
    if p.poll() is None:
        p.send_signal(sig)
    try:
        return p.wait(timeout=30)
    except subprocess.TimeoutExpired:
        p.kill()
        return p.wait()


def private_mounts():
    """This process (and its children) in a mount namespace of its own."""
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.unshare(0x00020000) != 0:  # CLONE_NEWNS
        return False
    return subprocess.run(["mount", "--make-rprivate", "/"]).returncode == 0


def case_lock():
    d = os.path.join(tmp, "lock")
    a = server(None, state=d, log=os.path.join(tmp, "lock-a.log"))
    if not serving(a):
        return fail("the first server did not start", a.log)
    a_id = open(a.log).read().split("asered: ")[1].split(" serving")[0]
    t0 = time.time()
    r = subprocess.run([ASERED, "--domain", DOMAIN, "--state-dir", d], capture_output=True, text=True, timeout=30)
    took = time.time() - t0
    if r.returncode != 2 or d not in r.stderr or ("pid %d" % a.pid) not in r.stderr or a_id not in r.stderr:
        fail("second server on a locked state dir: exit %d, %r" % (r.returncode, r.stderr))
    elif took > 5:
        fail("the refusal took %.1f s" % took)
    else:
        print("1. second server refused in %.2f s: %s" % (took, r.stderr.strip()))
    if client("--json", "reduce", MODEL, "--order", "1").returncode != 0:
        fail("the first server stopped serving after the refusal", a.log)
    stop(a)


def case_sigterm(big):
    d = os.path.join(tmp, "term")
    s = server("term-srv", state=d)
    serving(s)
    running = client("--detach", "sweep", big, "--points", "400", who="alice", check=True).stdout.strip()
    wait_load("running", 1)
    queued = [client("--detach", "reduce", MODEL, "--order", "1", who="bob", check=True).stdout.strip()
              for _ in range(5)]
    wait_load("queue_depth", 5)
    stop(s)
    rows = journal_rows(d)
    heard = {}
    for job, who in [(running, "alice")] + [(q, "bob") for q in queued]:
        st = rows.get((job, who), ("missing", ""))[0]
        out = client("--timeout", "2", "status", job, who=who).stdout  # no server: nothing to hear
        heard[job] = st
        if st not in TERMINAL:
            fail("job %s is %s in the journal after SIGTERM" % (job, st))
    if rows.get((running, "alice"), ("",))[0] != "CANCELLED" or any(heard[q] != "REJECTED" for q in queued):
        fail("SIGTERM: expected CANCELLED and 5 REJECTED, journal has %s" % heard)
    s2 = server("term-srv", state=d, log=os.path.join(tmp, "term2.log"))
    serving(s2)
    time.sleep(3.5)  # past the recovery hold
    for job, who in [(running, "alice")] + [(q, "bob") for q in queued]:
        out = client("--timeout", "5", "status", job, who=who).stdout
        if heard[job].lower() not in out:
            fail("after the restart %s says %r, the journal said %s" % (job, out.strip(), heard[job]))
    log = open(s2.log).read()
    if "0 queued jobs queued again, 0 interrupted jobs to run again" not in log:
        fail("the restart ran jobs that had ended at SIGTERM", s2.log)
    if journal_rows(d) != rows:
        fail("the journal changed across the restart")
    stop(s2)
    print("2. SIGTERM: 1 CANCELLED + 5 REJECTED journalled, read back the same, none run after the restart")


def case_failover(big):
    a_dir, b_dir = os.path.join(tmp, "fa"), os.path.join(tmp, "fb")
    a = server("srvA", state=a_dir)
    b = server("srvB", state=b_dir)
    serving(a) and serving(b)
    # 96 points (about 8 s here): the kill must land while frank's job runs.
    # With 24 (2 s) the two load polls below outlasted the job once under
    # CI load, and frank's job ended on srvA before the kill.
    frank = background("--server", "srvA", "--failover", "--json", "sweep", big, "--points", "96", who="frank")
    if not wait_load("running", 1):
        fail("frank's job never ran on srvA", a.log)
    gina = background("--server", "srvA", "--failover", "--json", "reduce", MODEL, "--order", "2", who="gina")
    if not wait_load("queue_depth", 1):
        fail("gina's job never queued on srvA", a.log)
    time.sleep(0.5)
    if frank.poll() is not None:
        fail("frank's job ended before the kill: the failover is not exercised")
    t_kill = time.time()
    stop(a, signal.SIGKILL)
    for p in (frank, gina):
        try:
            p.wait(timeout=90)
        except subprocess.TimeoutExpired:
            fail("a failed-over client did not finish: %s" % [l for _, l in p.lines][-6:], b.log)
        p.reader.join(5)
    moved = [t for t, line in frank.lines if "submitted again to asered srvB" in line]
    gone = [t for t, line in frank.lines if "asered srvA is gone" in line]
    if not moved or not gone:
        return fail("frank never failed over: %s" % [l for _, l in frank.lines][-5:])
    noticed = gone[0] - t_kill
    print("3. two servers: the waiting client noticed the kill after %.2f s and moved the job after %.2f s"
          % (noticed, moved[0] - t_kill))
    if noticed > 7.0:
        fail("a killed server was noticed after %.1f s with two servers (lease 4 s)" % noticed)
    jobs = {}
    for p, who in ((frank, "frank"), (gina, "gina")):
        doc = json.loads(open(p.out).read() or "{}")
        jobs[who] = doc.get("job_id", "")
        if p.returncode != 0 or doc.get("server") != "srvB":
            fail("%s's job: exit %s, server %s" % (who, p.returncode, doc.get("server")))
    # Both clients are gone. srvA comes back on its journal: both jobs are
    # srvB's now; srvA must run neither.
    a2 = server("srvA", state=a_dir, log=os.path.join(tmp, "srvA-2.log"))
    serving(a2)
    time.sleep(4)
    rows = journal_rows(a_dir)
    for who, job in jobs.items():
        st, to = rows.get((job, who), ("missing", ""))
        if to != "srvB":
            fail("srvA's journal has %s's job %s as %s (handed over to %r)" % (who, job, st, to), a2.log)
    if "recovery: 0 held jobs queued again" not in open(a2.log).read():
        fail("srvA queued again a job that srvB has", a2.log)
    for who, job in jobs.items():
        for _ in range(3):
            r = client("--json", "--timeout", "10", "result", job, who=who)
            st = client("--timeout", "5", "status", job, who=who).stdout
            if r.returncode != 0 or json.loads(r.stdout or "{}").get("server") != "srvB" or "succeeded" not in st:
                fail("a new process read %s's job as exit %d / %r" % (who, r.returncode, st.strip()))
    print("4. after the failover srvA restarted: both jobs handed over in its journal, run once (on srvB), "
          "and 6 of 6 new processes read srvB's outcome")
    stop(a2)
    stop(b)


def case_disk_full(big):
    d = os.path.join(tmp, "full")
    os.makedirs(d)
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", d]).returncode != 0:
        return fail("cannot mount a tmpfs")
    s = server("full-srv", state=d)
    serving(s)
    job = client("--detach", "sweep", big, "--points", "40", who="hana", check=True).stdout.strip()
    wait_load("running", 1)
    with open(os.path.join(d, "fill"), "wb") as f:
        try:
            while True:
                f.write(b"\0" * 65536)
                f.flush()
        except OSError:
            pass
    r = client("--json", "--timeout", "120", "result", job, who="hana")
    heard = json.loads(r.stdout or "{}")
    rows = journal_rows(d)
    st = rows.get((job, "hana"), ("missing", ""))[0]
    msg = r.stderr.strip()
    if r.returncode == 0 or st != "FAILED" or "could not record its result" not in msg:
        fail("disk full: the client heard exit %d %r, the journal holds %s" % (r.returncode, msg[-200:], st), s.log)
    os.remove(os.path.join(d, "fill"))
    stop(s)
    s2 = server("full-srv", state=d, log=os.path.join(tmp, "full2.log"))
    serving(s2)
    time.sleep(3.5)
    out = client("--timeout", "5", "status", job, who="hana").stdout
    if "failed" not in out or "0 interrupted jobs to run again" not in open(s2.log).read():
        fail("after the restart the job says %r" % out.strip(), s2.log)
    stop(s2)
    subprocess.run(["umount", d])
    print("5. disk full: FAILED (%s) heard and journalled, not run again after the restart" % msg[-90:])


def case_bad_dirs():
    d = os.path.join(tmp, "empty")
    os.makedirs(d)
    open(os.path.join(d, "asered.db"), "w").close()
    r = subprocess.run([ASERED, "--domain", DOMAIN, "--state-dir", d], capture_output=True, text=True, timeout=30)
    if r.returncode != 1 or os.path.join(d, "asered.db") not in r.stderr or "empty" not in r.stderr:
        fail("a 0-byte journal: exit %d %r" % (r.returncode, r.stderr))
    else:
        print("6. 0-byte journal refused: " + r.stderr.strip())
    ro = os.path.join(tmp, "ro")
    os.makedirs(ro)
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m,ro", "tmpfs", ro]).returncode != 0:
        return fail("cannot mount a read-only tmpfs")
    r = subprocess.run([ASERED, "--domain", DOMAIN, "--state-dir", ro], capture_output=True, text=True, timeout=30)
    if r.returncode != 1 or ro not in r.stderr or "read-only" not in r.stderr or "--reset-state" in r.stderr:
        fail("a read-only state dir: exit %d %r" % (r.returncode, r.stderr))
    else:
        print("7. read-only state dir: " + r.stderr.strip())
    subprocess.run(["umount", ro])


def case_models(big):
    d = os.path.join(tmp, "models")
    s = server("model-srv", state=d)
    serving(s)
    model_id = client("publish", MODEL, who="ivan", check=True).stdout.strip()
    blocker = client("--detach", "sweep", big, "--points", "40", who="ivan", check=True).stdout.strip()
    wait_load("running", 1)
    job = client("--detach", "reduce", model_id, "--order", "2", who="ivan", check=True).stdout.strip()
    wait_load("queue_depth", 1)
    stop(s, signal.SIGKILL)
    s2 = server("model-srv", state=d, log=os.path.join(tmp, "models2.log"))
    serving(s2)
    r = client("--json", "--timeout", "120", "result", job, who="ivan")
    if r.returncode != 0 or json.loads(r.stdout or "{}").get("reduced_order", 2) != 2:
        fail("the recovered job on model %s: exit %d %s" % (model_id, r.returncode, r.stderr.strip()[-200:]), s2.log)
    elif "1 published models restored" not in open(s2.log).read():
        fail("the restart did not say it restored the model", s2.log)
    else:
        print("8. model '%s' survived kill -9; the recovered job on it succeeded" % model_id)
    client("cancel", blocker, who="ivan")
    stop(s2)


def main():
    if os.geteuid() != 0 or not private_mounts():
        print("terminal_states: needs root for its mounts")
        return 1
    big = os.path.join(tmp, "big.json")
    subprocess.run([sys.executable, os.path.join(SRC, "tests", "service", "big_model.py"), big], check=True)
    cases = [case_lock, lambda: case_sigterm(big), lambda: case_failover(big), lambda: case_disk_full(big),
             case_bad_dirs, lambda: case_models(big)]
    only = os.environ.get("CASES")  # e.g. CASES=3 runs the failover case alone
    for i, case in enumerate(cases):
        if only and str(i + 1) not in only.split(","):
            continue
        before = len(failures)
        try:
            case()
            if len(failures) > before:
                print("  (the case above failed %d checks)" % (len(failures) - before))
        except Exception as e:  # a case that breaks must not hide the others
            fail("%s: %r" % (getattr(case, "__name__", "case"), e))
    print("terminal_states: %d failures" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    try:
        rc = main()
    finally:
        for p in started:
            if p.poll() is None:
                p.kill()
                p.wait()
        for m in ("full", "ro"):
            subprocess.run(["umount", os.path.join(tmp, m)], stderr=subprocess.DEVNULL)
        shutil.rmtree(tmp, ignore_errors=True)
    sys.exit(rc)
