"""asered: the Python client of the asered reduction service.

    import asered
    client = asered.Client(domain=5)                  # a server on DDS domain 5
    r = client.reduce(A, B, C, order=10, alpha="auto")
    r.reduced.A, r.hsv, r.error_bound, r.document     # NumPy arrays, the JSON as a dict

    job = client.submit("sweep", "wing.mat", points=40)
    job.status(); job.progress; job.cancel(); job.result(timeout=60)

    asered.Client(embedded=True)   # a server inside this process (no other process needed)

Every job is one of ase-client's job commands (sweep, reduce, study, analyze,
synthesize) and takes its options as keywords: alpha_min=0.1 is --alpha-min
0.1, a list is comma-separated, True is a flag (`ase-client reduce --help`
lists them). A model is a file path, arrays (A, B, C[, D]), any object with
A, B, C, D attributes (scipy.signal.StateSpace), or a Model; a scipy.sparse
A (reduce(A, B, C, E=M) for a descriptor model) is a sparse model, as an
ase-sparse/1 file is (path="auto" takes the low-rank path above 500 states,
path="lowrank" always).

Errors are exceptions: asered.Error for a bad option or model or no server
(the message is ase-client's), asered.JobError for a job that failed, was
cancelled or was rejected (its state and the server's message).
"""

import json
import os
import threading
import time
from datetime import timedelta

import numpy as np

from ._asered import ClientOptions as _ClientOptions
from ._asered import Client as _Client
from ._asered import Error, JobState, Model
from ._asered import SparseMatrix as _SparseMatrix

__all__ = ["Client", "Error", "JobError", "Job", "Result", "JobState", "Model"]


class JobError(Error):
    """A job that ended without succeeding: .state, .message, .job_id."""

    def __init__(self, result):
        self.state = result.state
        self.message = result.message
        self.job_id = result.job_id
        super().__init__(f"job {result.job_id} {_name(result.state)}: {result.message}")


def _name(state):
    return state.name.lower()


def _words(options):
    """Keyword options -> ase-client's words: alpha_min=0.1 -> --alpha-min 0.1."""
    words = []
    for key, value in options.items():
        if value is None or value is False:
            continue
        flag = "--" + key.replace("_", "-")
        if value is True:
            words.append(flag)
        elif isinstance(value, (list, tuple, np.ndarray)):
            words += [flag, ",".join(repr(float(v)) if isinstance(v, (float, np.floating)) else str(v)
                                     for v in value)]
        elif isinstance(value, (float, np.floating)):
            words += [flag, repr(float(value))]
        else:
            words += [flag, str(value)]
    return words


def _matrix(x, name):
    a = np.asarray(x, dtype=float)
    if a.ndim == 1:
        a = a.reshape(-1, 1) if name == "B" else a.reshape(1, -1)
    if a.ndim != 2:
        raise Error(f"{name}: a matrix has 2 dimensions, got {a.ndim}")
    return np.asfortranarray(a)


def _is_sparse(x):
    # scipy.sparse matrices and arrays, without importing SciPy for users who
    # do not have it.
    return hasattr(x, "tocoo") and hasattr(x, "nnz")


def _triplets(x, name):
    if not _is_sparse(x):
        x = _matrix(x, name)
        rows, cols = np.nonzero(x)
        return _SparseMatrix(x.shape[0], x.shape[1], rows.astype(np.int64), cols.astype(np.int64),
                             x[rows, cols].astype(float))
    c = x.tocoo()
    if len(c.shape) != 2:
        raise Error(f"{name}: a matrix has 2 dimensions, got {len(c.shape)}")
    return _SparseMatrix(c.shape[0], c.shape[1], np.asarray(c.row, dtype=np.int64),
                         np.asarray(c.col, dtype=np.int64), np.asarray(c.data, dtype=float))


def _dense(x, name):
    return _matrix(x.toarray(), name) if _is_sparse(x) else _matrix(x, name)


def as_model(model, E=None):
    """A Model from a path, (A, B, C[, D]), an object with A, B, C, D, or a Model.

    A scipy.sparse A (or a descriptor matrix E, sparse or not) makes a sparse
    descriptor model E x' = A x + B u, y = C x + D u, as an ase-sparse/1
    file is (path= chooses dense or low-rank); B, C and D are taken dense."""
    if isinstance(model, Model):
        return model
    if isinstance(model, (str, os.PathLike)):
        return Model.file(os.fspath(model))
    if isinstance(model, (tuple, list)) and len(model) in (3, 4):
        D = model[3] if len(model) == 4 else None
        if _is_sparse(model[0]) or E is not None:
            B, C = _dense(model[1], "B"), _dense(model[2], "C")
            D = _dense(D, "D") if D is not None else np.zeros((0, 0))
            return Model.sparse(_triplets(model[0], "A"), B, C, D,
                                _triplets(E, "E") if E is not None else _SparseMatrix())
        A, B, C = (_dense(m, n) for m, n in zip(model[:3], "ABC"))
        D = _dense(D, "D") if D is not None else np.zeros((0, 0))
        return Model.state_space(A, B, C, D)
    if E is not None:
        raise Error("E= goes with a model given as (A, B, C[, D])")
    if all(hasattr(model, k) for k in ("A", "B", "C", "D")):  # scipy.signal.StateSpace
        if getattr(model, "dt", None) not in (None,):
            raise Error("a discrete-time StateSpace: the service reduces continuous-time models")
        return Model.state_space(_matrix(model.A, "A"), _matrix(model.B, "B"), _matrix(model.C, "C"),
                                 _matrix(model.D, "D"))
    raise Error(f"not a model: {type(model).__name__} (a path, (A, B, C[, D]) or a StateSpace)")


class StateSpace:
    """A reduced model: A, B, C, D as NumPy arrays."""

    def __init__(self, m):
        self.A, self.B, self.C, self.D = (np.array(x) for x in (m.A, m.B, m.C, m.D))

    def __iter__(self):
        return iter((self.A, self.B, self.C, self.D))

    def __repr__(self):
        return f"StateSpace({self.A.shape[0]} states, {self.B.shape[1]} inputs, {self.C.shape[0]} outputs)"


class Result:
    """A succeeded job: the document as a dict, and for a reduction the
    reduced model, the HSVs, the error bound and the certified error."""

    def __init__(self, r):
        self.job_id = r.job_id
        self.server_id = r.server_id
        self.state = r.state
        self.document = json.loads(r.document) if r.document else {}
        red = r.reduced() if "reduced" in self.document and self.document["reduced"] else None
        self.reduced = StateSpace(red) if red is not None else None
        self.hsv = np.array(self.document.get("hsv", []), dtype=float)
        self.error_bound = self.document.get("error_bound")
        self.hinf_error = self.document.get("hinf_error")

    def __repr__(self):
        what = f", {self.reduced!r}" if self.reduced is not None else ""
        return f"Result({self.document.get('job', '?')} {self.job_id} on {self.server_id}{what})"


def _duration(seconds):
    return timedelta(seconds=1e6 if seconds is None else seconds)


class Job:
    """A submitted job: status(), progress, cancel(), result(timeout=None)."""

    def __init__(self, client, job_id):
        self._client = client
        self.job_id = job_id
        self._progress = (0.0, "")
        self._lock = threading.Lock()

    def _on_progress(self, fraction, stage):
        with self._lock:
            self._progress = (fraction, stage)
        if self._client._progress is not None:
            self._client._progress(fraction, stage)

    @property
    def progress(self):
        """(fraction, stage) last seen; refreshed from the server by status()."""
        with self._lock:
            return self._progress

    def status(self, wait=2.0):
        """The job's last status (state, progress, stage, message), or None."""
        s = self._client._c.status(self.job_id, _duration(wait))
        if s is not None and s.state == JobState.RUNNING:
            with self._lock:
                self._progress = (s.progress, s.stage)
        return s

    def cancel(self, wait=10.0):
        """Cancels the job unless it has ended; its last status (None: unknown)."""
        return self._client._c.cancel(self.job_id, _duration(wait))

    def result(self, timeout=None):
        """Waits for the end (timeout in s, None: no limit). A Result, or
        JobError when it failed, was cancelled or rejected; TimeoutError when
        the timeout passed first (the job goes on)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            step = 3600.0 if deadline is None else max(0.0, deadline - time.monotonic())
            r = self._client._c.wait(self.job_id, _duration(step), self._on_progress)
            if r is not None:
                if r.state != JobState.SUCCEEDED:
                    raise JobError(r)
                return Result(r)
            if deadline is not None:
                raise TimeoutError(f"job {self.job_id} did not end within {timeout} s")

    def __repr__(self):
        return f"Job({self.job_id})"


class Client:
    """A client of the asered servers of one DDS domain.

    domain, profile (a Fast DDS XML file), client_id, security (a DDS
    Security enclave KEYSTORE/NAME), server (a server id; default the least
    loaded), server_timeout (s), embedded (a server in this process, on a
    private loopback domain), progress (a callable(fraction, stage) told of
    every running job's progress)."""

    def __init__(self, domain=0, *, profile="", client_id="", security="", server="", server_timeout=10.0,
                 embedded=False, progress=None):
        o = _ClientOptions()
        o.domain = domain
        o.profile = profile
        o.client_id = client_id
        o.security = security
        o.server = server
        o.embedded = embedded
        o.server_timeout = _duration(server_timeout)
        self._c = _Client(o)
        self._progress = progress

    @property
    def client_id(self):
        return self._c.client_id

    def servers(self, wait=5.0):
        """The live servers (id, version, workers, running, capabilities...)."""
        return self._c.servers(_duration(wait))

    def jobs(self, wait=3.0):
        """This client id's jobs on the live servers: their last statuses
        (job_id, server_id, state, progress, stage, message), oldest first."""
        return self._c.jobs(_duration(wait))

    def publish(self, model, model_id=""):
        """Publishes a model for jobs to name; its id."""
        return self._c.publish(as_model(model), model_id)

    def submit(self, command, model, **options):
        """Submits an ase-client job command on a model; a Job."""
        if isinstance(model, str) and not os.path.exists(model) and "/" not in model and "." not in model:
            model = Model.published(model)
        return Job(self, self._c.submit(command, as_model(model), _words(options)))

    def run(self, command, model, timeout=None, **options):
        """submit(...).result(timeout)."""
        return self.submit(command, model, **options).result(timeout)

    def reduce(self, A=None, B=None, C=None, D=None, *, E=None, model=None, timeout=None, **options):
        """Balanced truncation: reduce(A, B, C[, D], order=10, alpha="auto",
        method="sqrt", ...) or reduce(model="wing.mat", order=10). A
        scipy.sparse A, or a descriptor matrix E=, is a sparse model
        (path="lowrank", adi_tol=, adi_shifts=...)."""
        if model is None:
            if A is None or B is None or C is None:
                raise Error("reduce: give A, B and C, or model=")
            model = as_model((A, B, C, D), E)
        elif E is not None:
            raise Error("reduce: E= goes with A, B, C, not with model=")
        return self.run("reduce", model, timeout, **options)

    def sweep(self, model, timeout=None, **options):
        return self.run("sweep", model, timeout, **options)

    def analyze(self, model, timeout=None, **options):
        return self.run("analyze", model, timeout, **options)

    def synthesize(self, model, timeout=None, **options):
        return self.run("synthesize", model, timeout, **options)

    def study(self, model, timeout=None, **options):
        return self.run("study", model, timeout, **options)
