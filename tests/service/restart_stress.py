#!/usr/bin/env python3
"""1000 jobs through a server killed (SIGKILL) and restarted on its journal.

Usage: restart_stress.py ASERED ASE_CLIENT SOURCE_DIR

On domain 182 (loopback, the built-in configuration), four clients run 250
one-job commands each, one after another, while the server is killed 5 times
at random moments and restarted 0.3 s later on the same state directory.
Every command must end with its result (it waits for the restart), and the
journal must hold each of the 1000 jobs once, SUCCEEDED, under its client:
nothing lost, no id run to two ends.

The driver is Python rather than bash. Its bash predecessor failed 1 CI run
and 5 of 15 local runs with no client output at all: when the last random kill
fell after the clients had finished, its final SIGTERM reached the server's
freshly forked bash child before that child had exec'd asered, and bash 5.2
(Debian 12) runs the parent's EXIT trap in such a child, so the child removed
the temporary directory with every result in it (bash then printed
"wait_for: No record of process N" from the child's rm). subprocess.Popen
returns only after exec, so a signal sent to it reaches the server itself.

Environment: PER_CLIENT (250), KILLS (5), STRESS_SEED (random; printed, so a
failing run can be replayed with the same kill times).
"""
import json
import os
import random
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

DOMAIN = "182"
CLIENTS = 4
JOB_SUCCEEDED = 2  # ase_wire::JOB_SUCCEEDED (idl/ase.idl JobState), as the journal stores it


def main():
    asered, client, src = sys.argv[1:4]
    per_client = int(os.environ.get("PER_CLIENT", "250"))
    kills = int(os.environ.get("KILLS", "5"))
    seed = int(os.environ.get("STRESS_SEED", str(random.SystemRandom().randrange(1 << 31))))
    total = CLIENTS * per_client
    model = os.path.join(src, "examples", "hammerand3.json")
    tmp = tempfile.mkdtemp(prefix="restart_stress.")
    server_log = open(os.path.join(tmp, "server.log"), "ab")
    lock = threading.Lock()
    running = {}  # client thread -> its current Popen, for cleanup
    stop = threading.Event()
    server = None

    def start_server():
        return subprocess.Popen(
            [asered, "--domain", DOMAIN, "--id", "stress-srv", "--workers", "2",
             "--retain-results", "2000", "--state-dir", os.path.join(tmp, "state")],
            stdout=subprocess.DEVNULL, stderr=server_log)

    outcomes = {k: [] for k in range(1, CLIENTS + 1)}

    def run_client(k):
        for i in range(1, per_client + 1):
            if stop.is_set():
                return
            out_path = os.path.join(tmp, f"c{k}.{i}.json")
            err_path = os.path.join(tmp, f"c{k}.{i}.err")
            with open(out_path, "wb") as out, open(err_path, "wb") as err:
                p = subprocess.Popen(
                    [client, "--domain", DOMAIN, "--client-id", f"c{k}", "--timeout", "20",
                     "--wait-for-restart", "30", "--json", "reduce", model, "--order", "1"],
                    stdout=out, stderr=err)
                with lock:
                    running[k] = p
                rc = p.wait()
                with lock:
                    running.pop(k, None)
            if rc == 0:
                outcomes[k].append(("ok", i))
            else:
                with open(err_path, errors="replace") as f:
                    lines = f.read().strip().splitlines()
                outcomes[k].append((f"failed (exit {rc}): {lines[-1] if lines else ''}", i))

    ok = False
    threads = []
    try:
        server = start_server()
        threads = [threading.Thread(target=run_client, args=(k,)) for k in range(1, CLIENTS + 1)]
        t0 = time.monotonic()
        for t in threads:
            t.start()
        # Kills at random moments within the first 0.25 s x PER_CLIENT (the
        # commands take about 0.25 s each here, four at once), each restarted
        # 0.3 s later.
        rng = random.Random(seed)
        times = sorted(round(rng.uniform(2, 0.25 * per_client), 2) for _ in range(kills))
        print(f"restart_stress: seed {seed}, kills at {times} s", flush=True)
        for at in times:
            time.sleep(max(0.5, at - (time.monotonic() - t0)))
            server.kill()
            server.wait()
            time.sleep(0.3)
            server = start_server()
        for t in threads:
            t.join()
        server.send_signal(signal.SIGTERM)
        server.wait(timeout=60)
        server = None

        failed = [(k, i, what) for k, rows in outcomes.items() for what, i in rows if what != "ok"]
        ended = sum(len(rows) for rows in outcomes.values())
        assert ended == total, f"{ended} of {total} commands ran"
        ids = {}
        for k in range(1, CLIENTS + 1):
            for i in range(1, per_client + 1):
                try:
                    with open(os.path.join(tmp, f"c{k}.{i}.json")) as f:
                        doc = json.load(f)
                except ValueError:
                    continue  # a command that failed (no document)
                assert doc["job_id"] not in ids, f"job id {doc['job_id']} returned twice"
                ids[doc["job_id"]] = f"c{k}"
        assert len(ids) == total - len(failed), f"{len(ids)} distinct job ids in {total - len(failed)} results"
        db = sqlite3.connect(os.path.join(tmp, "state", "asered.db"))
        rows = db.execute("SELECT job_id, client_id, state FROM jobs").fetchall()
        by_id = {}
        for job, owner, state in rows:
            by_id.setdefault(job, []).append((owner, state))
        for job, owner in ids.items():
            assert by_id.get(job) == [(owner, JOB_SUCCEEDED)], \
                f"job {job} of {owner} in the journal: {by_id.get(job)}"
        print(f"{len(ids)} results, each once in the journal, SUCCEEDED ({len(rows)} rows in all)")
        if failed:
            print(f"FAIL: {len(failed)} commands did not end with a result:")
            for k, i, what in failed[:10]:
                print(f"  c{k} command {i}: {what}")
            return 1
        with open(os.path.join(tmp, "server.log"), errors="replace") as f:
            restarts = f.read().count("interrupted jobs to run again")
        print(f"restart_stress: {kills} kills, {kills + 1} starts, {restarts} journal read-backs, "
              f"{total} of {total} jobs ended once: 1 passed, 0 failed")
        ok = True
        return 0
    finally:
        stop.set()
        with lock:
            for p in running.values():
                p.kill()
        for t in threads:
            t.join(timeout=60)
        if server is not None:
            server.kill()
            server.wait()
        if not ok:
            with open(os.path.join(tmp, "server.log"), errors="replace") as f:
                tail = f.read().splitlines()[-20:]
            print("server.log (last 20 lines):\n  " + "\n  ".join(tail), file=sys.stderr)
        server_log.close()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
