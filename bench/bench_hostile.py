"""Hostile files, failing disks, crashes: the classes of the hostile corpus with their tests' results, and a fuzz
run of the loaders (OBJ, PLY, glTF, GLB) on mutated real files.

    python -m bench.bench_hostile [--cases 10000] [--workers 2] [--seed 0] [--skip-tests]

Writes ``bench/results/hostile.md`` (and ``.json``): one row per class of the issue (what was found, the tests in
``tests/core/hostile/`` that hold it, their result from a pytest run made here), then the fuzz figures per format
(``bench.hostile_fuzz``: every outcome, the slowest case, the workers' peak memory under their 2 GiB cap, and any
finding). Needs ../shared/data for the fuzz seeds.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

from bench.common import ROOT, md_table, write_table
from bench.hostile_fuzz import HANG_SECONDS, MEMORY_LIMIT, OUTCOMES, run_fuzz

CLASSES = [
    ("1. Confinement", "a buffer uri of ../../etc/passwd, %2E%2E, /etc/passwd, /proc/self/environ (glTF and GLB) was "
     "read into the exported mesh; a short target's size leaked",
     [("test_confinement", ("test_a_uri_outside", "test_the_refusal_is_the_same", "test_symlinks",
                            "test_resolve", "test_data_uris", "test_the_command_line"))]),
    ("2. Devices, FIFOs, unbounded reads", "/dev/zero took 5.3 GB and 30 s, /dev/urandom 51 s, a FIFO hung",
     [("test_confinement", ("test_fifos_devices", "test_the_mesh_file_itself", "test_buffers_are_bounded"))]),
    ("3. Scene graphs", "2000 unnamed instances took 52 s (cubic naming); a 2^16 / 2^40-path DAG ran past 120 s",
     [("test_scene_graphs", ("",))]),
    ("4. Model folders and flags", "layers/hidden 1e9 hung or tried 352 GB; 32.5, true, -1, 100k-deep JSON, "
     "threshold \"abc\" were tracebacks; max_gap 1e9 (model or flag) ran past 120 s",
     [("test_model_folders", ("test_a_bad_model_json", "test_weights_that_are_not", "test_the_ranges",
                              "test_the_bundled", "test_the_command_line"))]),
    ("5. Write failures", "read-only or full disk, no permission, /proc/x, a path under a file: tracebacks; a failed "
     "--report after the mesh was written",
     [("test_writes", ("test_disk_failures", "test_unprivileged", "test_enospc", "test_writes_together",
                       "test_links"))]),
    ("6. Sidecar matching", "2000 stacked triangles + 20 entries: 32 s, 4.96 GB, then a traceback; a 100k-deep "
     "sidecar was a RecursionError (also as eval's default sidecar)",
     [("test_sidecars", ("test_stacked", "test_matching", "test_hostile_sidecars", "test_the_command_line"))]),
    ("7. kill -9 mid-write", "left .out.obj.l5uczq17.obj, which folder scans loaded",
     [("test_writes", ("test_kill_9",))]),
    ("8. Permissions", "outputs were 0600 whatever the umask; an overwritten 0644 file became 0600",
     [("test_writes", ("test_modes",))]),
    ("9. Valid OBJ refused", "a UTF-8 BOM, a \\ line continuation, a # comment at the end of an f line",
     [("test_obj", ("test_bom_continuations", "test_errors_after_a_continuation"))]),
    ("10. Small findings", "schema_version true accepted; a 5000-digit index echoed; torch's weights_only advice "
     "repeated; post-processing errors did not name the model folder",
     [("test_sidecars", ("test_json_depth", "test_long_numbers", "test_hostile_sidecars_are_one_short_error[schema")),
      ("test_model_folders", ("test_weights_refusal", "test_a_bad_model_json_is_one_error_naming_the_folder_and_the_"
                                                      "field[pp_", "test_a_bad_model_json_is_one_error_naming_the_"
                                                                   "folder_and_the_field[schema_true"))]),
    ("10. A 3M-face mesh over 10 vertices", "unwrap --model did not finish in 120 s / 6 GB",
     [("test_degenerate_meshes", ("",))]),
    ("11. Continuous editing never autosaved", "12 edits 0.5 s apart, then kill -9: all lost",
     [("test_crash_recovery", ("",)), ("test_keeping_edits", ("test_autosave",))]),
    ("12. Closing discards edits", "no prompt on close, No deleted the recovery, Yes opened another mesh silently",
     [("test_keeping_edits", ("test_save_labels", "test_a_mesh_without_a_file", "test_a_labels_file",
                              "test_closing", "test_the_close_question", "test_no_to_the", "test_a_recovery",
                              "test_opening_another"))]),
    ("13. Window stalls during a retrain", "107-157 ms while the artist edits (target 100 ms): the measured "
     "stalls are in bench/results/gui.md", [("test_keeping_edits", ("test_a_label_edit", "test_throttle"))]),
    ("Fuzz sample", "300 mutated real files in the suite (the full run is below)",
     [("test_fuzz_sample", ("",))]),
]


TEST_PATHS = ("tests/core/hostile", "tests/core/io/test_obj.py", "tests/gui/test_crash_recovery.py",
              "tests/gui/test_keeping_edits.py")
"""Where the classes' tests live: the hostile corpus, the OBJ reader's, and the app's edit-keeping ones."""


def run_tests() -> dict[tuple[str, str], dict]:
    """``{(module, test name): {"outcome", "seconds", "message"}}`` of a pytest run of :data:`TEST_PATHS`."""
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "hostile.xml"
        subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *TEST_PATHS,
                        f"--junitxml={xml}"], cwd=ROOT, capture_output=True, text=True)
        root = ET.parse(xml).getroot()
    out = {}
    for case in root.iter("testcase"):
        module = case.get("classname", "").split(".")[-1]
        outcome, message = "passed", ""
        for tag in ("failure", "error", "skipped"):
            node = case.find(tag)
            if node is not None:
                outcome, message = ("skipped" if tag == "skipped" else "failed"), (node.get("message") or "")[:160]
        out[(module, case.get("name"))] = {"outcome": outcome, "seconds": float(case.get("time", 0)),
                                          "message": message}
    return out


def class_rows(results: dict) -> tuple[list, list]:
    rows, data = [], []
    for name, finding, selectors in CLASSES:
        picked = {key: r for key, r in results.items()
                  for module, prefixes in selectors if key[0] == module and key[1].startswith(prefixes)}
        counts = {o: sum(r["outcome"] == o for r in picked.values()) for o in ("passed", "failed", "skipped")}
        tests = sorted({f"{m}.py::{n.split('[')[0]}" for m, n in picked})
        result = ", ".join(f"{v} {k}" for k, v in counts.items() if v) or "not run"
        notes = "; ".join(sorted({r["message"] for r in picked.values() if r["message"]}))[:200]
        rows.append([name, finding, "<br>".join(f"`{t}`" for t in tests), result + (f" ({notes})" if notes else ""),
                     f"{sum(r['seconds'] for r in picked.values()):.1f}"])
        data.append({"class": name, "tests": tests, **counts, "notes": notes})
    return rows, data


def fuzz_rows(summary: dict) -> list:
    rows = []
    for fmt, counts in summary["counts"].items():
        rows.append([fmt.upper(), counts["cases"], *(counts[o] for o in OUTCOMES)])
    total = {o: sum(c[o] for c in summary["counts"].values()) for o in ("cases",) + OUTCOMES}
    rows.append(["**all**", total["cases"], *(total[o] for o in OUTCOMES)])
    return rows


def report(class_table: tuple | None, summary: dict, seconds: float, args) -> str:
    parts = ["# Hostile inputs: classes and loader fuzz", ""]
    if class_table is not None:
        parts += ["Each class of the issue, the tests that hold it (`tests/core/hostile/`, the OBJ reader's and the "
                  "app's edit-keeping tests), run here by this script (every command-line case runs in a "
                  "subprocess under a 2 GiB RLIMIT_AS and an alarm, and must end with exit status 2, one line on "
                  "stderr, no traceback):", "",
                  md_table(["class", "found", "tests", "result", "s"], class_table[0]), ""]
    findings = "\n".join(f"- {f['format']} `{f['seed']}` mutation {f['mutation']}: **{f['outcome']}** {f['detail']}"
                         for f in summary["findings"]) or "- none"
    parts += [f"Loader fuzz: {sum(c['cases'] for c in summary['counts'].values())} mutated real files (seed "
              f"{args.seed}, {args.workers} worker processes, each capped at {MEMORY_LIMIT >> 30} GiB of address "
              f"space; a case counts as a hang past {HANG_SECONDS:.0f} s of CPU time, or when it does not answer "
              f"within 60 s) in {seconds:.0f} s:", "",
              md_table(["format", "cases", *OUTCOMES], fuzz_rows(summary)), "",
              f"Slowest case {summary['slowest_s']:.2f} s of wall time (the machine is shared; see its load above), "
              f"{summary['slowest_cpu_s']:.2f} s of CPU; peak worker memory {summary['peak_rss_mb']:.0f} MB. "
              "`error`: one GraphSeamError line; `fallback`: the one line of load_mesh's safety net for an "
              "exception a reader did not anticipate (not a traceback, but a reader to improve); `memory`: an "
              "allocation refused by the cap; `traceback`: an exception that escaped.", "",
              "Findings (every outcome other than loaded / error):", "", findings, ""]
    return "\n".join(parts)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", type=int, default=10000, help="fuzz cases (default 10000)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--skip-tests", action="store_true", help="fuzz only (no pytest run, no class table)")
    parser.add_argument("--name", default="hostile", help="results table name (default hostile)")
    args = parser.parse_args(argv)
    class_table = None if args.skip_tests else class_rows(run_tests())
    t = time.perf_counter()
    summary = run_fuzz(args.cases, workers=args.workers, seed=args.seed)
    seconds = time.perf_counter() - t
    write_table(args.name, report(class_table, summary, seconds, args),
                {"classes": None if class_table is None else class_table[1], "fuzz": summary,
                 "fuzz_seconds": seconds, "cases": args.cases, "seed": args.seed})
    bad = sum(c[o] for c in summary["counts"].values() for o in ("memory", "traceback", "hang"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
