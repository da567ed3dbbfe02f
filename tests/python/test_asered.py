"""The Python module `asered` against a real asered on loopback and in
embedded mode (issue 34). Run by ctest (python_module) as

    ASERED=build/asered ASE_CLIENT=build/ase-client ASE_DOMAIN=199 \
    PYTHONPATH=build/python python3 -m pytest tests/python

The NICONET building model (n = 48, m = p = 1) is read from
../shared/data/niconet/building.mat, never copied.
"""

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest
import scipy.signal
import scipy.sparse

import asered

HERE = os.path.dirname(os.path.abspath(__file__))
BUILDING = os.path.join(HERE, "..", "..", "..", "shared", "data", "niconet", "building.mat")
DOMAIN = int(os.environ.get("ASE_DOMAIN", "199"))


def chain(n):
    """A stable 'chain' model: -1 ... -n on the diagonal, 0.5 above."""
    A = np.diag(-1.0 - np.arange(n)) + np.diag(0.5 * np.ones(n - 1), 1)
    return A, np.ones((n, 1)), np.ones((1, n))


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    log = tmp_path_factory.mktemp("asered") / "asered.log"
    with open(log, "w") as out:
        p = subprocess.Popen([os.environ["ASERED"], "--domain", str(DOMAIN), "--workers", "2", "--id", "pytest"],
                             stdout=out, stderr=subprocess.STDOUT)
    yield p
    p.terminate()
    p.wait(timeout=60)


@pytest.fixture(scope="module")
def client(server):
    c = asered.Client(DOMAIN)
    assert [s.id for s in c.servers(wait=20)] == ["pytest"]
    return c


def ase_client_hsv(path, order):
    assert os.path.exists(path), f"reference data missing: {path}"
    out = subprocess.run([os.environ["ASE_CLIENT"], "--embedded", "--json", "reduce", path, "--order", str(order)],
                         check=True, capture_output=True, text=True).stdout
    return np.array(json.loads(out)["hsv"])


def test_building_on_the_server(client):
    reference = ase_client_hsv(BUILDING, 10)
    r = client.reduce(model=BUILDING, order=10, timeout=120)
    assert r.server_id == "pytest"
    assert r.reduced.A.shape == (10, 10) and r.reduced.B.shape == (10, 1) and r.reduced.C.shape == (1, 10)
    # The same HSVs as ase-client (the same job; 1e-12 of sigma_1 allows a
    # different BLAS thread count, timings.blas).
    assert np.max(np.abs(r.hsv - reference)) <= 1e-12 * reference[0]
    # The bound of [H] / Glover: 2 * the sum of the truncated HSVs.
    assert r.error_bound == pytest.approx(2 * reference[10:].sum(), rel=1e-10)
    assert r.document["job"] == "reduce"


def test_building_embedded():
    reference = ase_client_hsv(BUILDING, 10)
    c = asered.Client(embedded=True)
    r = c.reduce(model=BUILDING, order=10, timeout=120)
    assert r.server_id.startswith("embedded-")
    assert np.max(np.abs(r.hsv - reference)) <= 1e-12 * reference[0]


def test_numpy_arrays_and_a_statespace_like_object(client):
    A, B, C = chain(30)
    r = client.reduce(A, B, C, order=4, timeout=60)
    Ar, Br, Cr, Dr = r.reduced
    assert Ar.shape == (4, 4) and Br.shape == (4, 1) and Cr.shape == (1, 4) and Dr.shape == (1, 1)
    assert np.all(np.diff(r.hsv) <= 0) and r.hsv[-1] >= 0
    # The reduced model is stable (balanced truncation keeps stability).
    assert np.max(np.linalg.eigvals(Ar).real) < 0
    # DC gain within the bound: |G(0) - G_r(0)| <= 2 sum of the tail HSVs.
    g0 = (C @ np.linalg.solve(-A, B))[0, 0]
    gr0 = (Cr @ np.linalg.solve(-Ar, Br) + Dr)[0, 0]
    assert abs(g0 - gr0) <= r.error_bound * (1 + 1e-9)
    # The certified interval of ||G - G_r||inf holds the DC error, and its
    # lower end (a value attained) is under the bound; the upper end may pass
    # the bound by twice the relative tolerance (upper = (1 + 2 tol) lower, hinf_norm.h).
    h = r.hinf_error
    assert h["certified"], h
    assert abs(g0 - gr0) <= h["upper"] * (1 + 1e-9)
    assert h["lower"] <= r.error_bound * (1 + 1e-9)
    assert h["lower"] <= h["upper"] <= r.error_bound * (1 + 2 * h["tolerance"] + 1e-9)

    class Sys:  # scipy.signal.StateSpace's attributes
        def __init__(self):
            self.A, self.B, self.C, self.D = A, B, C, np.zeros((1, 1))
            self.dt = None
    r2 = client.reduce(model=Sys(), order=4, timeout=60)
    assert np.allclose(r2.hsv, r.hsv, rtol=1e-12, atol=0)
    r3 = client.reduce(model=scipy.signal.StateSpace(A, B, C, np.zeros((1, 1))), order=4, timeout=60)
    assert np.allclose(r3.hsv, r.hsv, rtol=1e-12, atol=0)
    with pytest.raises(asered.Error) as e:
        client.reduce(model=scipy.signal.StateSpace(A, B, C, np.zeros((1, 1)), dt=0.1), order=4)
    assert "discrete-time" in str(e.value)


def test_scipy_sparse_and_descriptor_models_take_the_low_rank_path(client):
    A, B, C = chain(120)
    dense = client.reduce(A, B, C, order=6, timeout=60)
    assert dense.document.get("path", "dense") == "dense"  # only sparse models say which path
    # A sparse model of 120 states takes the dense path by default (auto:
    # low-rank above 500 states), and says so.
    auto = client.reduce(scipy.sparse.csr_matrix(A), B, C, order=6, timeout=60)
    assert auto.document["path"] == "dense"
    assert np.max(np.abs(auto.hsv - dense.hsv)) <= 1e-12 * dense.hsv[0]
    for As in (scipy.sparse.csr_matrix(A), scipy.sparse.coo_array(A)):
        r = client.reduce(As, B, C, order=6, path="lowrank", timeout=120)
        assert r.document["path"] == "lowrank", r.document.get("path")
        # The ADI factors' HSVs agree with the dense Gramians' to the ADI
        # tolerance (relative to sigma_1; default --adi-tol 1e-10 on the
        # residual): the leading ones to 1e-6 of sigma_1 is a loose check
        # that still fails for a wrong matrix (a transposed A changes them at
        # 1e-2).
        k = min(len(r.hsv), 6)
        assert np.max(np.abs(r.hsv[:k] - dense.hsv[:k])) <= 1e-6 * dense.hsv[0], (r.hsv[:k], dense.hsv[:k])
        assert r.reduced.A.shape == (6, 6)
    # A descriptor E = 2 I: E x' = A x + B u is x' = (A/2) x + (B/2) u.
    E = scipy.sparse.identity(120, format="csc") * 2.0
    rd = client.reduce(scipy.sparse.csc_matrix(A), B, C, E=E, order=6, path="lowrank", timeout=120)
    half = client.reduce(A / 2, B / 2, C, order=6, timeout=60)
    assert rd.document["path"] == "lowrank"
    assert np.max(np.abs(rd.hsv[:6] - half.hsv[:6])) <= 1e-6 * half.hsv[0]
    # Bad triplets are named before anything is sent.
    bad = scipy.sparse.coo_matrix(([1.0, np.inf], ([0, 1], [0, 1])), shape=(120, 120))
    with pytest.raises(asered.Error) as e:
        client.reduce(bad, B, C, order=2)
    assert "A(1,1)" in str(e.value) and "infinite" in str(e.value), str(e.value)
    with pytest.raises(asered.Error) as e:
        client.reduce(scipy.sparse.csr_matrix(A), B[:100], C, order=2)
    assert "B" in str(e.value) and "100" in str(e.value), str(e.value)


def test_progress_callback_and_job_handle(client):
    seen = []
    c = asered.Client(DOMAIN, progress=lambda f, s: seen.append((f, s)))
    A, B, C = chain(300)
    job = c.submit("sweep", (A, B, C), points=8)
    r = job.result(timeout=300)
    assert r.document["job"] == "sweep"
    assert len(r.document["points"]) == 8
    assert seen, "no progress reported for a 300-state sweep of 8 alphas"
    assert all(0 <= f <= 1 for f, _ in seen)


def test_a_running_sweep_is_cancelled(client):
    A, B, C = chain(400)
    job = client.submit("sweep", (A, B, C), points=60)
    # Wait until it runs, then cancel.
    for _ in range(200):
        s = job.status(wait=1)
        if s is not None and s.state == asered.JobState.RUNNING:
            break
        time.sleep(0.05)
    ended = job.cancel(wait=30)
    assert ended is not None and ended.state == asered.JobState.CANCELLED
    with pytest.raises(asered.JobError) as e:
        job.result(timeout=30)
    assert e.value.state == asered.JobState.CANCELLED
    # The job list of this client id holds it, cancelled, on this server.
    listed = {j.job_id: j for j in client.jobs()}
    assert job.job_id in listed, sorted(listed)
    assert listed[job.job_id].state == asered.JobState.CANCELLED
    assert listed[job.job_id].server_id == "pytest"


def test_a_nan_model_is_an_exception_naming_it(client):
    A, B, C = chain(5)
    A[2, 3] = np.nan
    with pytest.raises(asered.Error) as e:
        client.reduce(A, B, C, order=2)
    assert "A" in str(e.value) and ("NaN" in str(e.value) or "finite" in str(e.value)), str(e.value)


def test_a_bad_option_is_ase_clients_message(client):
    A, B, C = chain(5)
    with pytest.raises(asered.Error) as e:
        client.reduce(A, B, C, order=2, method="fastest")
    assert "--method" in str(e.value) and "fastest" in str(e.value)
    with pytest.raises(asered.Error) as e:
        client.reduce(A, B, C, ordr=2)
    assert "--ordr" in str(e.value)


def test_a_job_the_server_refuses_carries_its_message(client):
    # An unstable model with --band (frequency-limited BT needs a stable model):
    # refused or failed on the server, with its reason.
    A, B, C = chain(6)
    A[0, 0] = 0.5
    with pytest.raises(asered.JobError) as e:
        client.reduce(A, B, C, order=2, band="1:10", timeout=60)
    assert e.value.state in (asered.JobState.FAILED, asered.JobState.REJECTED)
    assert "stable" in e.value.message, e.value.message


def test_the_example_script_reduces_cdplayer(tmp_path):
    example = os.path.join(HERE, "..", "..", "examples", "python", "reduce_niconet.py")
    out = subprocess.run([sys.executable, example, "-o", str(tmp_path / "cd.png")],
                         check=True, capture_output=True, text=True, timeout=120).stdout
    assert "CDplayer.mat: 120 -> 12 states on embedded-" in out, out
    # Issue 30's certified value for CDplayer at order 12: 6.3748 (an
    # independent refined search agreed to 1e-9).
    lower = float(out.split("||G - G_r||inf in [")[1].split(",")[0])
    assert abs(lower - 6.3748) < 1e-4, out
    assert (tmp_path / "cd.png").stat().st_size > 1000


def test_two_embedded_clients_have_a_server_each():
    A, B, C = chain(6)
    a, b = asered.Client(embedded=True), asered.Client(embedded=True)
    ra, rb = a.reduce(A, B, C, order=2, timeout=60), b.reduce(A, B, C, order=2, timeout=60)
    assert ra.server_id != rb.server_id
    assert np.allclose(ra.hsv, rb.hsv, rtol=1e-12, atol=0)


def test_a_study_over_a_mach_axis_returns_one_family_as_arrays(client, tmp_path):
    """Issue 33 through the module: a reduce study over two Mach models on the
    server; the family (aligned local truncations, the default) as one
    stack of 2 x 15 models, and each Mach's family flutter speed within 0.5 %
    of its full model's (parametric_test measures 3.4e-3 and 2.4e-3)."""
    paths = []
    for mach in ("0", "0.5"):
        path = tmp_path / f"goland-m{mach}.json"
        subprocess.run([os.environ["ASE_CLIENT"], "generate", "goland", "--mach", mach, "-o", str(path)],
                       check=True, capture_output=True)
        paths.append(str(path))
    r = client.study(paths[0], speeds="60:200:15", order=10, mach_models=paths[1], mach=[0, 0.5], timeout=120)
    d = r.document
    assert d["basis"]["kind"] == "aligned" and d["mach"] == [0, 0.5]
    A = np.array(d["family"]["A"])
    assert A.shape == (30, 10, 10), A.shape
    assert [p["mach"] for p in d["points"][::15]] == [0, 0.5]
    assert len(d["midpoints"]) == 28
    for f in d["flutter_by_mach"]:
        assert f["relative_error"] < 0.005, f
    assert d["flutter_by_mach"][0]["full"]["value"] > d["flutter_by_mach"][1]["full"]["value"]
