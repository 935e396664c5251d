"""Reads and validates a wallsync run folder (DESIGN.md, "Report contract").

read_run(folder) returns a Run: the columns of frames.csv, cluster.csv and
timing.csv (one per column: numbers as array.array, names and text as lists),
the events (events.csv when it is there, else summary.json's), and
summary.json. Anything missing or malformed raises InputError whose message is
one line naming the file and, where there is one, the line:
"DIR/frames.csv:7: error: ...".
Extra columns are allowed (the contract welcomes more fields); the contract's
columns must be in the header. Columns added later (frames.csv's
wake_error_us) are read when the header has them and are all NaN in older
files. An empty metric cell means "does not apply" and reads as NaN.
Inputs must be regular files (a FIFO would block, a device never ends) and
fit Limits: the plots need every value in memory, so a CSV is streamed row by
row into compact arrays, up to a row and a size cap the error names.
Standard library only; no state, no threads.
"""

import array
import csv
import dataclasses
import json
import math
import os
import re
import stat

SUMMARY_SCHEMA = "wallsync.summary/1"
REQUIRED_FILES = ("frames.csv", "cluster.csv", "timing.csv", "summary.json")


@dataclasses.dataclass(frozen=True)
class Limits:
    """What the report reads at most. The plots need every value, so each CSV
    row stays in memory (about 100 bytes as arrays) and takes ~7 us to check:
    16 million rows (8 nodes at 60 Hz for 9 hours) report in ~2 minutes and
    ~2.3 GB. The byte cap refuses a larger file at once rather than after
    reading most of it; the record cap bounds what one line may hold."""
    summary_bytes: int = 64 << 20
    csv_bytes: int = 2 << 30
    csv_rows: int = 16_000_000
    record_bytes: int = 1 << 20  # one CSV record; the writer's are < 200 bytes


class InputError(Exception):
    """Bad input: the message is the complete one-line error."""


def _size(n):
    for unit, shift in (("GiB", 30), ("MiB", 20), ("KiB", 10)):
        if n >= 1 << shift:
            return f"{n / (1 << shift):.3g} {unit}"
    return f"{n} bytes"


_FILE_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
               (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def _not_regular(path, mode):
    if stat.S_ISDIR(mode):
        return InputError(f"{path}: error: is a folder, expected a file")
    kind = next((k for test, k in _FILE_KINDS if test(mode)), "not a file")
    return InputError(f"{path}: error: is not a regular file ({kind})")


def open_input(path, max_bytes, why_capped):
    """Opens a regular file of at most max_bytes for reading (binary)."""
    try:
        # Checked before opening: opening a FIFO blocks, a device may act.
        mode = os.stat(path).st_mode
        if not stat.S_ISREG(mode):
            raise _not_regular(path, mode)
        # O_NONBLOCK: should a FIFO replace the file meanwhile, open returns.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise InputError(f"{path}: error: missing; a run folder holds "
                         f"{', '.join(REQUIRED_FILES)}") from None
    except OSError as e:
        raise InputError(f"{path}: error: cannot read: {e.strerror}") from None
    f = os.fdopen(fd, "rb")
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        f.close()
        raise _not_regular(path, info.st_mode)
    if info.st_size > max_bytes:
        f.close()
        raise too_big(path, info.st_size, max_bytes, why_capped)
    return f


def too_big(path, size, max_bytes, why_capped):
    shown = f"is {size} bytes" if size is not None else "grew while read"
    return InputError(f"{path}: error: {shown}, over the report's cap of {_size(max_bytes)} "
                      f"({why_capped})")


def read_text(path, max_bytes, why_capped):
    with open_input(path, max_bytes, why_capped) as f:
        try:
            data = f.read(max_bytes + 1)
        except OSError as e:
            raise InputError(f"{path}: error: cannot read: {e.strerror}") from None
    if len(data) > max_bytes:
        raise too_big(path, None, max_bytes, why_capped)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[:e.start].count(b"\n") + 1
        raise InputError(f"{path}:{line}: error: not UTF-8 text") from None


_INT = re.compile(r"-?[0-9]+\Z")
_NUM = re.compile(r"-?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?\Z")
_STATE = re.compile(r"[A-Z][A-Z_]*\Z")
_INT64_MIN, _INT64_MAX = -(1 << 63), (1 << 63) - 1


def _shown(cell):
    return repr(cell if len(cell) <= 40 else cell[:40] + "...")


# The parsers run once per cell of a long run, hence the bound names and the
# repeated rather than shared checks.
_match_int, _match_num, _isfinite, _NAN = _INT.match, _NUM.match, math.isfinite, math.nan


def integer(cell):
    if not _match_int(cell):
        raise ValueError(f"{_shown(cell)} is not an integer")
    # Bounded before int(): a long digit string costs time, and the column is int64.
    if len(cell) > 20 or not _INT64_MIN <= int(cell) <= _INT64_MAX:
        raise ValueError(f"{_shown(cell)} is out of range")
    return int(cell)


def count(cell):
    if not _match_int(cell):
        raise ValueError(f"{_shown(cell)} is not an integer")
    if len(cell) > 20 or not _INT64_MIN <= int(cell) <= _INT64_MAX:
        raise ValueError(f"{_shown(cell)} is out of range")
    value = int(cell)
    if value < 0:
        raise ValueError(f"{_shown(cell)} is negative")
    return value


def number(cell):
    # Only plain decimals: "nan" and "inf" are not what the writer produces,
    # and neither is a decimal too large for a double ("1e999" reads as inf).
    if not _match_num(cell):
        raise ValueError(f"{_shown(cell)} is not a number")
    value = float(cell)
    if not _isfinite(value):
        raise ValueError(f"{_shown(cell)} is out of range (not a finite number)")
    return value


def metric(cell):
    # An empty cell is a metric that does not apply (the first frame's interval).
    return _NAN if cell == "" else number(cell)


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

# Numbers go into typed arrays (8 bytes a value, and numpy reads them without
# a copy); names repeat on every row, so each distinct one is stored once.
_TYPECODES = {integer: "q", count: "q", number: "d", metric: "d", flag: "b"}
_INTERNED = (name, state)


def _store(parse):
    """(column, append) for values that parse returns."""
    if parse in _TYPECODES:
        column = array.array(_TYPECODES[parse])
        return column, column.append
    column = []
    if parse in _INTERNED:
        seen = {}
        return column, lambda v: column.append(seen.setdefault(v, v))
    return column, column.append


def _records(f, path, limits, budget):
    """The file's lines as text for csv.reader. budget[0] is what the record
    being read may still take; the caller refills it after each record, so a
    line (or a quoted cell spanning lines) cannot grow without bound."""
    read, left, line_num = f.readline, limits.csv_bytes, 0
    while True:
        try:
            line = read(budget[0] + 1)
        except OSError as e:
            raise InputError(f"{path}:{line_num + 1}: error: cannot read: {e.strerror}") from None
        if not line:
            return
        line_num += 1
        budget[0] -= len(line)
        if budget[0] < 0:
            raise InputError(f"{path}:{line_num}: error: record longer than "
                             f"{_size(limits.record_bytes)}")
        left -= len(line)
        if left < 0:
            raise too_big(path, None, limits.csv_bytes, _CSV_WHY)
        try:
            line = line.decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(f"{path}:{line_num}: error: not UTF-8 text") from None
        yield line


_CSV_WHY = "its plots need every value in memory"


def _listed(cells):
    joined = ",".join(cells)
    return joined if len(joined) <= 200 else joined[:200] + "..."


def read_csv(path, columns, later_columns=(), limits=None):
    """Returns {column: values} and the number of rows; a later column the
    header lacks is all NaN."""
    limits = limits or Limits()
    names = [c[0] for c in columns]
    budget = [limits.record_bytes]
    with open_input(path, limits.csv_bytes, _CSV_WHY) as f:
        reader = csv.reader(_records(f, path, limits, budget), strict=True)
        try:
            header = next(reader, None)
            if header is None:
                whole = names + [n for n, _ in later_columns]
                raise InputError(f"{path}:1: error: empty file, expected the header line "
                                 f"{','.join(whole)}")
            missing = [n for n in names if n not in header]
            if missing:
                raise InputError(f"{path}:1: error: header lacks column(s) {', '.join(missing)}")
            present = [c for c in later_columns if c[0] in header]
            absent = [n for n, _ in later_columns if n not in header]
            table, where = {}, []
            for n, parse in tuple(columns) + tuple(present):
                table[n], append = _store(parse)
                where.append((n, header.index(n), parse, append))
            width, rows = len(header), 0
            budget[0] = limits.record_bytes
            for cells in reader:
                budget[0] = limits.record_bytes
                if len(cells) != width:
                    raise InputError(f"{path}:{reader.line_num}: error: {len(cells)} cells, "
                                     f"expected {width} ({_listed(header)})")
                if rows == limits.csv_rows:
                    raise InputError(f"{path}:{reader.line_num}: error: more than "
                                     f"{limits.csv_rows} rows, the most the report reads "
                                     f"({_CSV_WHY})")
                try:
                    for n, i, parse, append in where:
                        append(parse(cells[i]))
                except ValueError as e:
                    raise InputError(f"{path}:{reader.line_num}: error: column {n}: {e}") from None
                rows += 1
        except csv.Error as e:
            raise InputError(f"{path}:{reader.line_num}: error: {e}") from None
    for n in absent:
        table[n] = array.array("d", [math.nan]) * rows
    return table, rows


def _reject_constant(token):
    raise ValueError(f"{token} is not valid JSON")


def _finite(token):
    value = float(token)
    if not math.isfinite(value):
        raise ValueError(f"{_shown(token)} is out of range (not a finite number)")
    return value


def _json_shown(value):
    try:
        shown = json.dumps(value)
    except (RecursionError, ValueError):
        return f"a nested {type(value).__name__}"
    return shown if len(shown) <= 40 else shown[:40] + "..."


def _fail(path, key, message):
    raise InputError(f"{path}: error: {key} {message}")


def _check_int(path, key, value):
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        _fail(path, key, f"is {_json_shown(value)}, expected a non-negative integer")


def _check_str(path, key, value):
    if not isinstance(value, str):
        _fail(path, key, f"is {_json_shown(value)}, expected a string")


def _check_stats(path, key, value):
    if not isinstance(value, dict):
        _fail(path, key, "is not an object {p50, p95, p99, max, mean}")
    for field in ("p50", "p95", "p99", "max", "mean"):
        v = value.get(field)
        # null is how the writer spells "no samples" (NaN).
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
            _fail(path, f"{key}.{field}", f"is {_json_shown(v)}, expected a number or null")
        if field not in value:
            _fail(path, f"{key}.{field}", "is missing")


def read_summary(path, limits=None):
    limits = limits or Limits()
    text = read_text(path, limits.summary_bytes, "a summary is a few KiB per node")
    try:
        doc = json.loads(text, parse_constant=_reject_constant, parse_float=_finite)
    except json.JSONDecodeError as e:
        raise InputError(f"{path}:{e.lineno}:{e.colno}: error: not valid JSON: {e.msg}") from None
    except RecursionError:
        raise InputError(f"{path}: error: arrays or objects nested too deeply to read "
                         "(a summary nests 4 levels)") from None
    except ValueError as e:
        raise InputError(f"{path}: error: {e}") from None
    if not isinstance(doc, dict):
        raise InputError(f"{path}:1: error: expected a JSON object")
    if doc.get("schema") != SUMMARY_SCHEMA:
        _fail(path, "schema", f"is {_json_shown(doc.get('schema'))}, expected \"{SUMMARY_SCHEMA}\"")
    if "true_time_source" in doc:  # absent in older summaries
        _check_str(path, "true_time_source", doc["true_time_source"])
    if "complete" in doc and not isinstance(doc["complete"], bool):  # absent in older summaries
        _fail(path, "complete", "is not true or false")
    nodes = doc.get("nodes")
    if not isinstance(nodes, dict):
        _fail(path, "nodes", "is not an object")
    for node, entry in nodes.items():
        key = f"nodes.{node if len(node) <= 40 else node[:40] + '...'}"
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

    def __init__(self, folder, limits):
        self.folder = folder

        def path(name):
            return os.path.join(folder, name)

        self.summary = read_summary(path("summary.json"), limits)
        self.frames, self.frame_rows = read_csv(path("frames.csv"), FRAMES_COLUMNS,
                                                FRAMES_LATER_COLUMNS, limits)
        self.cluster, self.cluster_rows = read_csv(path("cluster.csv"), CLUSTER_COLUMNS,
                                                   limits=limits)
        self.timing, self.timing_rows = read_csv(path("timing.csv"), TIMING_COLUMNS,
                                                 limits=limits)
        events_path = path("events.csv")
        if os.path.exists(events_path):
            table, rows = read_csv(events_path, EVENTS_COLUMNS, limits=limits)
            self.events = [{"frame": table["frame"][i], "node": table["node"][i] or None,
                            "kind": table["kind"][i], "detail": table["detail"][i]}
                           for i in range(rows)]
        else:
            self.events = list(self.summary["cluster"]["events"])
        # summary.json's order is NodeId order; nodes only the CSVs know come after.
        self.nodes = list(self.summary["nodes"].keys())
        known = set(self.nodes)
        # dict.fromkeys: the distinct names in order of first appearance, without
        # a Python loop over every row.
        for names in (self.frames["node"], self.timing["node"]):
            for n in dict.fromkeys(names):
                if n not in known:
                    known.add(n)
                    self.nodes.append(n)


def read_run(folder, limits=None):
    try:
        mode = os.stat(folder).st_mode
    except (FileNotFoundError, NotADirectoryError):
        raise InputError(f"{folder}: error: no such folder") from None
    except OSError as e:
        raise InputError(f"{folder}: error: cannot read: {e.strerror}") from None
    if not stat.S_ISDIR(mode):
        kind = "a regular file" if stat.S_ISREG(mode) else \
            next((k for test, k in _FILE_KINDS if test(mode)), "not a folder")
        raise InputError(f"{folder}: error: is not a folder ({kind}), expected a run folder")
    # Missing files first, all named at once: the usual mistake is the wrong folder.
    missing = [f for f in REQUIRED_FILES if not os.path.exists(os.path.join(folder, f))]
    if missing:
        first = os.path.join(folder, missing[0])
        raise InputError(f"{first}: error: missing" +
                         (f" (also missing: {', '.join(missing[1:])})" if missing[1:] else "") +
                         f"; a run folder holds {', '.join(REQUIRED_FILES)}")
    return Run(folder, limits or Limits())
