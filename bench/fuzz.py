#!/usr/bin/env python3
"""Coverage-guided fuzzing of every parser of outside input (atheris / libFuzzer, one child process per harness).

The harnesses are test/fuzz_targets.py's (RSI XML in both modes, RDT packets, Modbus frames, activate_cmd, mate
files, STEP, Lua task files, controller/limits YAML, input channel messages). Each runs for ``--seconds`` (120 by
default) with libFuzzer's mutator, guided by the coverage of this package's Python code (atheris instruments
``etasl_ros_control`` and, for the Modbus harness, ``pymodbus``). A crash is any exception other than the
parser's own error type; a hang is one input that takes longer than ``--timeout-s`` (1 s). The inputs that found
new coverage are kept (the smallest first, a bounded number per harness) in test/fuzz_corpus/<harness>/, where
test/test_fuzz_corpus.py replays them in ``make test``; a crashing or hanging input is kept there too.

Prints one row per harness and, last, the JSON object it writes to results/bench-fuzz.json:
``{"harnesses": [{"name", "seconds", "execs", "execs_per_s", "crashes", "hangs", "peak_rss_mb", "corpus_kept",
"artifacts"}], "engine": "atheris X"}``.

Usage: .venv/bin/python bench/fuzz.py [--seconds S] [--only NAME,...] [--merge] [--keep N] [--list]
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test"))
sys.path.insert(0, str(ROOT / "src"))

import fuzz_targets  # noqa: E402

MAX_KEEP_BYTES = 64 * 1024


def _child(name: str, seconds: int, timeout_s: int, corpus: str, artifacts: str, max_len: int) -> None:
    """Runs in the child: instrument, warm up on the seeds, then hand over to libFuzzer (which exits)."""
    import logging
    import atheris
    logging.disable(logging.CRITICAL)     # parsers log what they refuse: millions of lines otherwise
    include = ["etasl_ros_control"] + (["pymodbus"] if name.startswith("modbus") else [])
    with atheris.instrument_imports(include=include):
        h = fuzz_targets.HARNESSES[name]
        for s in h.seeds():
            h.target(s)                   # imports (instrumented) and first-call caches before the clock runs
    sys.stdout.flush()
    argv = [sys.argv[0], corpus, f"-max_total_time={seconds}", f"-timeout={timeout_s}", "-rss_limit_mb=4096",
            "-print_final_stats=1", f"-artifact_prefix={artifacts}/", f"-max_len={max_len}"]
    atheris.Setup(argv, h.target)
    atheris.Fuzz()


def _stat(text: str, key: str) -> int | None:
    m = re.findall(rf"stat::{key}:\s+(\d+)", text)
    if m:
        return int(m[-1])
    return None


def _last_count(text: str) -> int | None:
    m = re.findall(r"^#(\d+)\s", text, flags=re.M)
    return int(m[-1]) if m else None


def run_harness(name: str, seconds: int, timeout_s: int, keep: int) -> dict:
    """Fuzz one harness in a child process; keep the new corpus; return its row."""
    h = fuzz_targets.HARNESSES[name]
    work = Path(tempfile.mkdtemp(prefix=f"fuzz-{name}-"))
    corpus, artifacts = work / "corpus", work / "artifacts"
    corpus.mkdir()
    artifacts.mkdir()
    seeds = h.seeds()
    kept = fuzz_targets.corpus_files(name)
    for i, s in enumerate(seeds):
        (corpus / f"seed-{i}").write_bytes(s)
    for p in kept:
        shutil.copy(p, corpus / p.name)
    start = {p.name for p in corpus.iterdir()}
    max_len = max(4096, 2 * max(len(s) for s in seeds))
    t0 = time.monotonic()
    cmd = [sys.executable, __file__, "--child", name, "--seconds", str(seconds), "--timeout-s", str(timeout_s),
           "--corpus", str(corpus), "--artifacts", str(artifacts), "--max-len", str(max_len)]
    # its own session: a child stuck where libFuzzer's alarm cannot reach (native code, or a forked helper of
    # the parser) is killed with everything it started, counted as a hang, and the next harness still runs
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors="replace",
                            env=fuzz_targets.env_for_children(), start_new_session=True)
    try:
        log, _ = proc.communicate(timeout=seconds + 300)
        stuck = None
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        log, _ = proc.communicate()
        stuck = (f"child still running {seconds + 300} s after its start: an input hung beyond libFuzzer's "
                 f"-timeout (native code or a forked helper); the input is not known")
    wall = time.monotonic() - t0
    execs = _stat(log, "number_of_executed_units") or _last_count(log)
    arts = sorted(artifacts.iterdir())
    crashes = [a for a in arts if a.name.startswith(("crash-", "oom-", "leak-"))]
    hangs = [a for a in arts if a.name.startswith(("timeout-", "slow-unit-"))]
    if stuck:
        hangs.append(stuck)
    elif proc.returncode != 0 and not arts:
        crashes = ["child exited %d: %s" % (proc.returncode, log.strip().splitlines()[-1:] or "")]
    # keep the smallest new inputs (new coverage) and every artifact, so make test replays them
    dest = fuzz_targets.CORPUS / name
    dest.mkdir(parents=True, exist_ok=True)
    new = sorted((p for p in corpus.iterdir() if p.name not in start and p.stat().st_size <= MAX_KEEP_BYTES),
                 key=lambda p: (p.stat().st_size, p.name))
    room = max(0, keep - len(kept))
    for p in new[:room]:
        shutil.copy(p, dest / p.name)
    for a in crashes + hangs:
        if isinstance(a, Path):
            shutil.copy(a, dest / a.name)
    peak = _stat(log, "peak_rss_mb")
    row = {"name": name, "what": h.doc, "seconds": round(wall, 1), "execs": execs,
           "execs_per_s": round(execs / wall, 1) if execs and wall > 0 else None,
           "crashes": len(crashes), "hangs": len(hangs), "peak_rss_mb": peak,
           "corpus_kept": len(fuzz_targets.corpus_files(name)),
           "artifacts": [str(a.name) if isinstance(a, Path) else a for a in crashes + hangs]}
    if crashes or hangs:
        tail = [ln for ln in log.splitlines() if ln.strip()][-25:]
        row["log_tail"] = tail
    shutil.rmtree(work, ignore_errors=True)
    return row


def _version(dist: str) -> str:
    """The installed distribution's version (atheris has no ``__version__``)."""
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version(dist)
    except PackageNotFoundError:
        return "?"


def _cell(v, width: int) -> str:
    """A table cell: a figure that was not measured prints as '-', never as 0."""
    return f"{v:{width}.0f}" if isinstance(v, (int, float)) else f"{'-':>{width}s}"


def _old_rows(path: str) -> list[dict]:
    """--merge: the harness rows of an earlier result file; a damaged file is named and its rows dropped (the new
    rows are still written)."""
    try:
        rows = json.loads(Path(path).read_text()).get("harnesses")
        if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
            raise ValueError("'harnesses' is not a list of objects")
        return rows
    except (OSError, ValueError, AttributeError) as e:
        print(f"bench/fuzz.py: --merge: {path} is damaged ({e}); writing only this run's harnesses", file=sys.stderr)
        return []


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=int, default=120, help="fuzzing time per harness [s] (default 120)")
    ap.add_argument("--timeout-s", type=int, default=1, help="an input slower than this is a hang [s] (default 1)")
    ap.add_argument("--only", default="", help="comma-separated harness names")
    ap.add_argument("--keep", type=int, default=24, help="corpus inputs kept per harness (default 24)")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench-fuzz.json"))
    ap.add_argument("--merge", action="store_true",
                    help="keep the other harnesses' rows of --out (re-run some harnesses only)")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--corpus", help=argparse.SUPPRESS)
    ap.add_argument("--artifacts", help=argparse.SUPPRESS)
    ap.add_argument("--max-len", type=int, default=4096, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        _child(a.child, a.seconds, a.timeout_s, a.corpus, a.artifacts, a.max_len)
        return 0
    if a.list:
        for n, h in fuzz_targets.HARNESSES.items():
            print(f"{n:18s} {h.doc}")
        return 0
    if a.seconds < 1 or a.timeout_s < 1 or a.keep < 0:
        ap.error("--seconds and --timeout-s must be >= 1, --keep >= 0")
    names = [n for n in a.only.split(",") if n] or list(fuzz_targets.HARNESSES)
    unknown = [n for n in names if n not in fuzz_targets.HARNESSES]
    if unknown:
        ap.error(f"unknown harness {unknown}; valid: {', '.join(fuzz_targets.HARNESSES)}")
    import atheris
    rows = []
    print(f"{'harness':18s} {'s':>6s} {'execs':>9s} {'exec/s':>8s} {'crash':>5s} {'hang':>4s} {'rss MB':>6s}")
    for n in names:
        r = run_harness(n, a.seconds, a.timeout_s, a.keep)
        rows.append(r)
        print(f"{n:18s} {r['seconds']:6.0f} {_cell(r['execs'], 9)} {_cell(r['execs_per_s'], 8)} {r['crashes']:5d} "
              f"{r['hangs']:4d} {_cell(r['peak_rss_mb'], 6)}", flush=True)
        for ln in r.get("log_tail", []):
            print("    " + ln)
    if a.merge and Path(a.out).exists():
        new = {r["name"] for r in rows}
        old = _old_rows(a.out)
        order = list(fuzz_targets.HARNESSES)
        rows = sorted([r for r in old if r.get("name") not in new] + rows,
                      key=lambda r: order.index(r["name"]) if r.get("name") in order else len(order))
    out = {"harnesses": rows, "engine": f"atheris {_version('atheris')} (libFuzzer)", "timeout_s": a.timeout_s}
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    from etasl_ros_control.jsonfile import write_json
    write_json(a.out, out)
    print(json.dumps(out))
    return 1 if any(r["crashes"] or r["hangs"] for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
