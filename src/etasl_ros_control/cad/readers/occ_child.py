"""Open CASCADE reads in throw-away children: every STEP file is read by a fresh child of one small server process.

Open CASCADE dies on some malformed files (a segmentation fault on an entity reference of the wrong type, found by
bench/fuzz.py) and can spin on others: that must end a child, never the node or CLI reading the file. And its
statics keep state from read to read: after 26 000 reads in one process bench/fuzz.py saw a read spin for minutes in
StepData_StepReaderData::SetEntityNumbers on a file a fresh process reads in 1.6 s. So no read happens in the caller:
the server (started on first use, ``python -m`` this module, one per caller process) imported Open CASCADE once and
reads nothing itself; each request forks a child from that same clean state, the child reads the file and sends the
result back pickled. (A fork of the caller would copy the caller's state; multiprocessing's own fork server re-runs
the caller's main script in the server.)

Protocol (one line each way): request a JSON list ``[timeout_s, step path, result path]``; replies ``pid <n>`` and
``exit <signal>`` (0: the child wrote the result file: ``("ok", StepAssembly)``, ``("cad", line, reason)`` for a
CadImportError, ``("bug", text)`` for any other exception).
"""
from __future__ import annotations

import json
import os
import pickle
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time

from ...exceptions import CadImportError

#: how long one Open CASCADE read may take in the child [s]
OCC_READ_TIMEOUT_S = 120.0
#: how long the server may take to start (it imports Open CASCADE) and to answer [s]
SERVER_START_TIMEOUT_S = 60.0

_CRASH_SIGNALS = (signal.SIGSEGV, signal.SIGBUS, signal.SIGILL, signal.SIGFPE, signal.SIGABRT)


class OccChild:
    """The caller's side: starts the server on first use; one request at a time (thread-safe)."""

    def __init__(self) -> None:
        self._proc: subprocess.Popen | None = None
        self._buf = b""
        self._lock = threading.Lock()

    def read(self, path: str, timeout_s: float = OCC_READ_TIMEOUT_S):
        """The StepAssembly of ``path`` as a fresh child read it (step_reader._read_checked).

        Raises:
            CadImportError: the file's own problem, or the child crashed (signal) or overran ``timeout_s``.
            RuntimeError: the server cannot be started or stops answering; a reader bug (its text).
        """
        fd, result = tempfile.mkstemp(prefix="occ-read-", suffix=".pickle")
        os.close(fd)
        try:
            with self._lock:
                sig = self._request_with_restart(path, timeout_s, result)
            if sig == signal.SIGALRM:
                raise CadImportError(path, None, f"Open CASCADE did not finish reading it within {timeout_s:g} s")
            if sig:
                raise CadImportError(path, None, f"Open CASCADE crashed reading it (signal {sig}): a malformed entity "
                                                 "or an entity reference of the wrong type; re-export the file from "
                                                 "the CAD tool")
            with open(result, "rb") as fh:
                kind, *rest = pickle.load(fh)
        finally:
            os.unlink(result)
        if kind == "ok":
            return _unpack(rest[0])
        if kind == "cad":
            raise CadImportError(path, rest[0], rest[1])
        raise RuntimeError(f"STEP reader bug on {path}: {rest[0]}")

    def close(self) -> None:
        """Stop the server (it also ends by itself when the caller exits: its stdin closes)."""
        with self._lock:
            self._stop()

    # ------------------------------------------------------------------ internals
    def _request_with_restart(self, path: str, timeout_s: float, result: str) -> int:
        for attempt in (0, 1):              # a server that died since the last request is restarted once
            try:
                proc = self._server()
                proc.stdin.write((json.dumps([timeout_s, os.path.abspath(path), result]) + "\n").encode())
                proc.stdin.flush()
                self._reply("pid", SERVER_START_TIMEOUT_S)
                return self._reply("exit", timeout_s + SERVER_START_TIMEOUT_S)
            except (BrokenPipeError, EOFError) as e:
                self._stop()
                if attempt:
                    raise RuntimeError(f"the Open CASCADE read server stopped answering: {e}") from None
        raise AssertionError("unreachable")

    def _server(self) -> subprocess.Popen:
        if self._proc is None or self._proc.poll() is not None:
            env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
                       PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
            self._proc = subprocess.Popen([sys.executable, "-m", __name__], stdin=subprocess.PIPE,
                                          stdout=subprocess.PIPE, env=env, close_fds=True)
            self._buf = b""
        return self._proc

    def _reply(self, key: str, timeout_s: float) -> int:
        deadline = time.monotonic() + timeout_s
        fd = self._proc.stdout.fileno()
        while b"\n" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                self._stop()                # a server that does not answer is not asked again
                raise RuntimeError(f"the Open CASCADE read server gave no '{key}' reply within {timeout_s:g} s")
            chunk = os.read(fd, 256)
            if not chunk:
                raise EOFError(f"it exited with code {self._proc.wait()}")
            self._buf += chunk
        line, self._buf = self._buf.split(b"\n", 1)
        word, _, value = line.decode().partition(" ")
        if word != key:
            raise EOFError(f"unexpected reply {line!r}")
        return int(value)

    def _stop(self) -> None:
        if self._proc is not None:
            self._proc.kill()
            self._proc.wait()
            self._proc = None


_CHILD = OccChild()


def read_in_child(path: str, timeout_s: float = OCC_READ_TIMEOUT_S):
    """The process-wide reader (see OccChild.read)."""
    return _CHILD.read(path, timeout_s)


# ------------------------------------------------------------------ shapes across the pipe
_TOPO = {"face": "TopAbs_FACE", "edge": "TopAbs_EDGE", "vertex": "TopAbs_VERTEX"}


def _pack(asm):
    """The assembly with each part's solid as Open CASCADE binary bytes and no feature shapes (they are not
    picklable; a feature's shape is the ``index``-th face / edge / vertex of its part's solid)."""
    import io
    from OCP.BinTools import BinTools
    for part in {id(c.part): c.part for c in asm.components.values()}.values():
        buf = io.BytesIO()
        BinTools.Write_s(part.shape, buf)
        part.shape = buf.getvalue()
        for f in part.features:
            f.shape = None
    return asm


def _unpack(asm):
    """Inverse of _pack in the caller: the solids read back, each feature's shape found by its index."""
    import io
    from OCP import TopAbs
    from OCP.BinTools import BinTools
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS, TopoDS_Shape
    from OCP.collections import IndexedMap_TopoDS_Shape_TopTools_ShapeMapHasher as ShapeMap
    for part in {id(c.part): c.part for c in asm.components.values()}.values():
        shape = TopoDS_Shape()
        BinTools.Read_s(shape, io.BytesIO(part.shape))
        part.shape = shape
        maps = {}
        for topo, kind in _TOPO.items():
            maps[topo] = ShapeMap()
            TopExp.MapShapes_s(shape, getattr(TopAbs, kind), maps[topo])
        cast = {"face": TopoDS.Face, "edge": TopoDS.Edge, "vertex": TopoDS.Vertex}
        for f in part.features:
            f.shape = cast[f.topo](maps[f.topo].FindKey(f.index + 1))
    return asm


# ------------------------------------------------------------------ server (python -m)
def _child(path: str, timeout_s: float, result: str) -> None:
    for sig in _CRASH_SIGNALS + (signal.SIGALRM,):
        signal.signal(sig, signal.SIG_DFL)      # die of it, so the server sees which signal
    signal.setitimer(signal.ITIMER_REAL, timeout_s)
    from .step_reader import _read_checked
    try:
        out = ("ok", _pack(_read_checked(path)))
    except CadImportError as e:
        out = ("cad", e.line, e.reason)
    except BaseException as e:  # noqa: BLE001 - reported to the caller as a reader bug, with its text
        out = ("bug", f"{type(e).__name__}: {e}")
    with open(result, "wb") as fh:
        pickle.dump(out, fh)
    os._exit(0)                                 # no atexit handlers or buffers of the server in the child


def serve() -> None:
    """The server loop: one forked child per request line on stdin; replies on the stdout it was started with."""
    out = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)                         # Open CASCADE prints to stdout: keep it out of the replies
    import OCP.STEPCAFControl  # noqa: F401 - loaded once here, so no child pays for it
    import OCP.XCAFApp  # noqa: F401
    from . import step_reader  # noqa: F401
    for raw in sys.stdin.buffer:
        timeout_s, path, result = json.loads(raw)
        pid = os.fork()
        if pid == 0:
            _child(path, float(timeout_s), result)
        os.write(out, f"pid {pid}\n".encode())
        _, status = os.waitpid(pid, 0)
        os.write(out, f"exit {os.WTERMSIG(status) if os.WIFSIGNALED(status) else 0}\n".encode())


if __name__ == "__main__":
    serve()
