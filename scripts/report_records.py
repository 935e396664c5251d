"""Reads and validates a wallsync run folder (DESIGN.md, "Report contract").

read_run(folder) returns a Run: the columns of frames.csv, cluster.csv and
timing.csv (as Python lists, one per column), the events (events.csv when it
is there, else summary.json's), and summary.json. Anything missing or
malformed raises InputError whose message is one line naming the file and,
where there is one, the line: "DIR/frames.csv:7: error: ...".
Extra columns are allowed (the contract welcomes more fields); the contract's
columns must be in the header. Columns added later (frames.csv's
wake_error_us) are read when the header has them and are all NaN in older
files. An empty metric cell means "does not apply" and reads as NaN.
Standard library only; no state, no threads.
"""

import csv
import io
import json
import math
import os
import re

SUMMARY_SCHEMA = "wallsync.summary/1"
REQUIRED_FILES = ("frames.csv", "cluster.csv", "timing.csv", "summary.json")


class InputError(Exception):
    """Bad input: the message is the complete one-line error."""


_INT = re.compile(r"-?[0-9]+\Z")
_NUM = re.compile(r"-?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?\Z")
_STATE = re.compile(r"[A-Z][A-Z_]*\Z")


def _shown(cell):
    return repr(cell if len(cell) <= 40 else cell[:40] + "...")


def integer(cell):
    if not _INT.match(cell):
        raise ValueError(f"{_shown(cell)} is not an integer")
    return int(cell)


def count(cell):
    value = integer(cell)
    if value < 0:
        raise ValueError(f"{_shown(cell)} is negative")
    return value


def number(cell):
    # Only plain decimals: "nan" and "inf" are not what the writer produces.
    if not _NUM.match(cell):
        raise ValueError(f"{_shown(cell)} is not a number")
    return float(cell)


def metric(cell):
    return math.nan if cell == "" else number(cell)


def flag(cell):
    if cell not in ("0", "1"):
        raise ValueError(f"{_shown(cell)} is not 0 or 1")
    return cell == "1"


def name(cell):
    if cell == "":
        raise ValueError("is empty")
    return cell


def text(cell):
    return cell


def state(cell):
    if not _STATE.match(cell):
        raise ValueError(f"{_shown(cell)} is not a genlock state (UNLOCKED, LOCKING, LOCKED)")
    return cell


FRAMES_COLUMNS = (
    ("node", name), ("frame", count), ("retrace", integer), ("t_present_ns", integer),
    ("ms_render", metric), ("ms_gpu", metric), ("ms_barrier_wait", metric),
    ("ms_vsync_wait", metric), ("ms_between_presents", metric),
    ("ms_until_displayed", metric), ("missed_retraces", count),
)
# Added after the contract's columns; files written before still read.
FRAMES_LATER_COLUMNS = (("wake_error_us", metric),)
CLUSTER_COLUMNS = (
    ("frame", count), ("swap_skew_us", metric), ("split", flag),
    ("barrier_latency_us", metric), ("nodes_in_barrier", count), ("late_nodes", text),
)
TIMING_COLUMNS = (
    ("node", name), ("t_s", number), ("clock_offset_error_us", metric),
    ("genlock_phase_error_us", metric), ("genlock_state", state),
)
EVENTS_COLUMNS = (("frame", count), ("node", text), ("kind", name), ("detail", text))


def read_text(path):
    try:
        with open(path, "rb") as f:
            data = f.read()
    except FileNotFoundError:
        raise InputError(f"{path}: error: missing; a run folder holds "
                         f"{', '.join(REQUIRED_FILES)}") from None
    except IsADirectoryError:
        raise InputError(f"{path}: error: is a folder, expected a file") from None
    except OSError as e:
        raise InputError(f"{path}: error: cannot read: {e.strerror}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[:e.start].count(b"\n") + 1
        raise InputError(f"{path}:{line}: error: not UTF-8 text") from None


def read_csv(path, columns, later_columns=()):
    """Returns {column: [values]} and the number of rows; a later column the
    header lacks is all NaN."""
    names = [c[0] for c in columns]
    reader = csv.reader(io.StringIO(read_text(path), newline=""), strict=True)
    try:
        header = next(reader, None)
        if header is None:
            raise InputError(f"{path}:1: error: empty file, expected the header line "
                             f"{','.join(names)}")
        missing = [n for n in names if n not in header]
        if missing:
            raise InputError(f"{path}:1: error: header lacks column(s) {', '.join(missing)}")
        present = [c for c in later_columns if c[0] in header]
        absent = [n for n, _ in later_columns if n not in header]
        where = [(n, header.index(n), parse) for n, parse in tuple(columns) + tuple(present)]
        table = {n: [] for n, _, _ in where}
        rows = 0
        for cells in reader:
            line = reader.line_num
            if len(cells) != len(header):
                raise InputError(f"{path}:{line}: error: {len(cells)} cells, expected "
                                 f"{len(header)} ({','.join(header)})")
            for n, i, parse in where:
                try:
                    table[n].append(parse(cells[i]))
                except ValueError as e:
                    raise InputError(f"{path}:{line}: error: column {n}: {e}") from None
            rows += 1
    except csv.Error as e:
        raise InputError(f"{path}:{reader.line_num}: error: {e}") from None
    for n in absent:
        table[n] = [math.nan] * rows
    return table, rows


def _reject_constant(token):
    raise ValueError(f"{token} is not valid JSON")


def _fail(path, key, message):
    raise InputError(f"{path}: error: {key} {message}")


def _check_int(path, key, value):
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        _fail(path, key, f"is {json.dumps(value)}, expected a non-negative integer")


def _check_str(path, key, value):
    if not isinstance(value, str):
        _fail(path, key, f"is {json.dumps(value)}, expected a string")


def _check_stats(path, key, value):
    if not isinstance(value, dict):
        _fail(path, key, "is not an object {p50, p95, p99, max, mean}")
    for field in ("p50", "p95", "p99", "max", "mean"):
        v = value.get(field)
        # null is how the writer spells "no samples" (NaN).
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
            _fail(path, f"{key}.{field}", f"is {json.dumps(v)}, expected a number or null")
        if field not in value:
            _fail(path, f"{key}.{field}", "is missing")


def read_summary(path):
    try:
        doc = json.loads(read_text(path), parse_constant=_reject_constant)
    except json.JSONDecodeError as e:
        raise InputError(f"{path}:{e.lineno}:{e.colno}: error: not valid JSON: {e.msg}") from None
    except ValueError as e:
        raise InputError(f"{path}: error: {e}") from None
    if not isinstance(doc, dict):
        raise InputError(f"{path}:1: error: expected a JSON object")
    if doc.get("schema") != SUMMARY_SCHEMA:
        _fail(path, "schema", f"is {json.dumps(doc.get('schema'))}, expected \"{SUMMARY_SCHEMA}\"")
    if "true_time_source" in doc:  # absent in older summaries
        _check_str(path, "true_time_source", doc["true_time_source"])
    nodes = doc.get("nodes")
    if not isinstance(nodes, dict):
        _fail(path, "nodes", "is not an object")
    for node, entry in nodes.items():
        key = f"nodes.{node}"
        if not isinstance(entry, dict):
            _fail(path, key, "is not an object")
        _check_str(path, f"{key}.status", entry.get("status"))
        _check_int(path, f"{key}.frames_presented", entry.get("frames_presented"))
        if isinstance(entry.get("missed_retraces"), bool) or \
                not isinstance(entry.get("missed_retraces"), int):
            _fail(path, f"{key}.missed_retraces", "is not an integer")
        for m in ("ms_barrier_wait", "ms_vsync_wait", "ms_between_presents"):
            _check_stats(path, f"{key}.{m}", entry.get(m))
    cluster = doc.get("cluster")
    if not isinstance(cluster, dict):
        _fail(path, "cluster", "is not an object")
    for m in ("swap_skew_us", "barrier_latency_us"):
        _check_stats(path, f"cluster.{m}", cluster.get(m))
    _check_int(path, "cluster.split_swaps", cluster.get("split_swaps"))
    events = cluster.get("events")
    if not isinstance(events, list):
        _fail(path, "cluster.events", "is not a list")
    for i, e in enumerate(events):
        key = f"cluster.events[{i}]"
        if not isinstance(e, dict):
            _fail(path, key, "is not an object")
        _check_int(path, f"{key}.frame", e.get("frame"))
        if e.get("node") is not None:
            _check_str(path, f"{key}.node", e.get("node"))
        _check_str(path, f"{key}.kind", e.get("kind"))
        _check_str(path, f"{key}.detail", e.get("detail", ""))
    return doc


class Run:
    """One run folder's records, validated."""

    def __init__(self, folder):
        self.folder = folder
        self.summary = read_summary(os.path.join(folder, "summary.json"))
        self.frames, self.frame_rows = read_csv(os.path.join(folder, "frames.csv"),
                                                FRAMES_COLUMNS, FRAMES_LATER_COLUMNS)
        self.cluster, self.cluster_rows = read_csv(os.path.join(folder, "cluster.csv"),
                                                   CLUSTER_COLUMNS)
        self.timing, self.timing_rows = read_csv(os.path.join(folder, "timing.csv"),
                                                 TIMING_COLUMNS)
        events_path = os.path.join(folder, "events.csv")
        if os.path.exists(events_path):
            table, rows = read_csv(events_path, EVENTS_COLUMNS)
            self.events = [{"frame": table["frame"][i], "node": table["node"][i] or None,
                            "kind": table["kind"][i], "detail": table["detail"][i]}
                           for i in range(rows)]
        else:
            self.events = list(self.summary["cluster"]["events"])
        # summary.json's order is NodeId order; nodes only the CSVs know come after.
        self.nodes = list(self.summary["nodes"].keys())
        known = set(self.nodes)
        for n in self.frames["node"] + self.timing["node"]:
            if n not in known:
                known.add(n)
                self.nodes.append(n)


def read_run(folder):
    if not os.path.isdir(folder):
        raise InputError(f"{folder}: error: no such folder")
    # Missing files first, all named at once: the usual mistake is the wrong folder.
    missing = [f for f in REQUIRED_FILES if not os.path.exists(os.path.join(folder, f))]
    if missing:
        first = os.path.join(folder, missing[0])
        raise InputError(f"{first}: error: missing" +
                         (f" (also missing: {', '.join(missing[1:])})" if missing[1:] else "") +
                         f"; a run folder holds {', '.join(REQUIRED_FILES)}")
    return Run(folder)
