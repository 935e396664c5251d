#!/usr/bin/python3
"""plot_report.py DIR: turns a wallsync run folder into DIR/report.html.

Reads frames.csv, cluster.csv, timing.csv, summary.json (and events.csv when
present) through report_records, draws the plots with matplotlib's Agg
backend into DIR/plots/*.png, and writes DIR/report.html, which embeds the
same PNGs as base64 data URIs so it stands alone, with the summary tables.
Exit status: 0 done; 2 bad input (one line naming the file and line);
1 other failures (matplotlib missing, a file that cannot be written; no
half-written file or .tmp is left behind).
`wallsync report DIR` runs this script with /usr/bin/python3.
"""

import base64
import html
import io
import math
import os
import sys

import report_records
from report_records import InputError

PROG = "wallsync report"
MAX_LEGEND_NODES = 12
MAX_LINE_POINTS = 4000  # per series; longer ones are drawn as a min/max envelope
MAX_LISTED_EVENTS = 500
STATE_COLOURS = {"UNLOCKED": "#d62728", "LOCKING": "#ff7f0e", "LOCKED": "#2ca02c"}
METRIC_TITLES = {
    "ms_render": "render (ms)", "ms_gpu": "GPU (ms)", "ms_barrier_wait": "barrier wait (ms)",
    "ms_vsync_wait": "vsync wait (ms)", "ms_between_presents": "frame interval (ms)",
    "ms_until_displayed": "FrameStart to display (ms)", "wake_error_us": "wake-up error (us)",
}


class ReportFailure(Exception):
    """Not the input's fault (a file that cannot be written, matplotlib
    missing): the message says what failed. (Not RuntimeError, whose
    subclasses include RecursionError.)"""


class Plots:
    """Draws each plot; a plot with nothing to show is skipped with a reason."""

    def __init__(self, run, np, plt):
        self.run, self.np, self.plt = run, np, plt
        self.f = run.frames
        self.by_node = self._group(run.frames["node"])
        self.timing_by_node = self._group(run.timing["node"])

    def _group(self, names):
        """{node: its row indices, ascending}, in the run's node order so colours
        match across plots; one sort, not a pass per node (a run may be long)."""
        np, nodes = self.np, self.run.nodes
        code = {n: k for k, n in enumerate(nodes)}  # run.nodes holds every name
        codes = np.fromiter((code[n] for n in names), dtype=np.int64, count=len(names))
        counts = np.bincount(codes, minlength=len(nodes))
        rows = np.split(np.argsort(codes, kind="stable"), np.cumsum(counts)[:-1])
        return {n: rows[k] for k, n in enumerate(nodes) if counts[k]}

    def _figure(self, title, xlabel, ylabel, height=3.6):
        fig, ax = self.plt.subplots(figsize=(10, height))
        ax.set_title(title)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(axis="y", useOffset=False)  # "+1.666e1" hides the value read
        return fig, ax

    def _legend(self, ax, count):
        if count == 0:
            return
        if count <= MAX_LEGEND_NODES:
            ax.legend(fontsize="small", ncol=min(count, 6), loc="best")
        else:
            ax.text(0.99, 0.97, f"{count} nodes", transform=ax.transAxes, ha="right", va="top")

    def _line(self, ax, x, y, **style):
        """Plots y over x, finite points only, as a min/max envelope when long."""
        np = self.np
        keep = np.isfinite(y)
        x, y = x[keep], y[keep]
        if len(x) == 0:
            return False
        order = np.argsort(x, kind="stable")
        x, y = x[order], y[order]
        if len(x) > MAX_LINE_POINTS:
            # Keep every spike: each bucket contributes its minimum and maximum.
            buckets = np.array_split(np.arange(len(x)), MAX_LINE_POINTS // 2)
            x = np.repeat([x[b[0]] for b in buckets], 2)
            y = np.ravel([(y[b].min(), y[b].max()) for b in buckets])
        ax.plot(x, y, linewidth=0.9, **style)
        return True

    def _column(self, table, key, index):
        return self.np.asarray(table[key], dtype=float)[index]

    def per_node_lines(self, title, table, groups, xkey, ykey, xlabel, ylabel, why_empty):
        fig, ax = self._figure(title, xlabel, ylabel)
        drawn = 0
        for node, index in groups.items():
            drawn += self._line(ax, self._column(table, xkey, index),
                                self._column(table, ykey, index), label=node)
        if not drawn:
            self.plt.close(fig)
            return None, why_empty
        self._legend(ax, drawn)
        return fig, None

    def frame_interval(self):
        if len(self.by_node) > MAX_LEGEND_NODES:
            fig, why = self.frame_interval_band()
        else:
            fig, why = self.per_node_lines(
                "Frame interval per node (ms_between_presents)", self.f, self.by_node, "frame",
                "ms_between_presents", "frame", "ms", "no frame intervals in frames.csv")
        marks = sorted({e["frame"] for e in self.run.events})
        if fig is not None and len(marks) <= 40:  # more would hide the data
            for frame in marks:
                fig.axes[0].axvline(frame, color="grey", linestyle=":", linewidth=0.8)
        return fig, why

    def frame_interval_band(self):
        """Many nodes: per frame the minimum, median and maximum over the nodes."""
        np = self.np
        frames = np.asarray(self.f["frame"], dtype=np.int64)
        interval = np.asarray(self.f["ms_between_presents"], dtype=float)
        keep = np.isfinite(interval)
        if not keep.any():
            return None, "no frame intervals in frames.csv"
        frames, interval = frames[keep], interval[keep]
        order = np.lexsort((interval, frames))
        frames, interval = frames[order], interval[order]
        starts = np.flatnonzero(np.r_[True, frames[1:] != frames[:-1]])
        ends = np.r_[starts[1:], len(frames)]
        x = frames[starts].astype(float)
        median = interval[(starts + ends - 1) // 2]  # sorted within a frame
        fig, ax = self._figure(f"Frame interval over {len(self.by_node)} nodes "
                               "(ms_between_presents)", "frame", "ms")
        self._line(ax, x, interval[ends - 1], color="#d62728", label="max")
        self._line(ax, x, median, color="#1f77b4", label="median")
        self._line(ax, x, interval[starts], color="#2ca02c", label="min")
        ax.legend(fontsize="small")
        return fig, None

    def distribution(self, key, title):
        np, unit = self.np, "us" if key.endswith("_us") else "ms"
        values = {n: self._column(self.f, key, ix) for n, ix in self.by_node.items()}
        values = {n: v[np.isfinite(v)] for n, v in values.items()}
        values = {n: v for n, v in values.items() if len(v)}
        if not values:
            return None, f"no {key} values in frames.csv"
        fig, ax = self._figure(title, unit, "frames")
        everything = np.concatenate(list(values.values()))
        bins = np.histogram_bin_edges(everything, bins=60)
        if len(values) <= MAX_LEGEND_NODES:
            for n, v in values.items():
                ax.hist(v, bins=bins, histtype="step", label=n)
            self._legend(ax, len(values))
        else:
            ax.hist(everything, bins=bins, label=f"all {len(values)} nodes")
            ax.legend(fontsize="small")
        return fig, None

    def swap_skew(self):
        np, c = self.np, self.run.cluster
        frames = np.asarray(c["frame"], dtype=float)
        skew = np.asarray(c["swap_skew_us"], dtype=float)
        fig, ax = self._figure("Swap skew per frame (split swaps marked)", "frame", "us")
        if not self._line(ax, frames, skew, label="swap skew"):
            self.plt.close(fig)
            return None, "no swap skew values in cluster.csv"
        split = np.asarray(c["split"], dtype=bool)
        if split.any():
            ax.scatter(frames[split], np.nan_to_num(skew[split]), marker="x", s=14, linewidths=0.8,
                       color="#d62728", zorder=3, label=f"split swap ({int(split.sum())})")
        ax.legend(fontsize="small")
        return fig, None

    def barrier_latency(self):
        np, c = self.np, self.run.cluster
        fig, ax = self._figure("Barrier latency (last Ready in to last Swap out)", "frame", "us")
        if not self._line(ax, np.asarray(c["frame"], dtype=float),
                          np.asarray(c["barrier_latency_us"], dtype=float)):
            self.plt.close(fig)
            return None, "no barrier latency in cluster.csv (swaplock off?)"
        return fig, None

    def timing_lines(self, key, title):
        return self.per_node_lines(title, self.run.timing, self.timing_by_node, "t_s", key,
                                   "run time (s)", "us", f"no {key} values in timing.csv")

    def genlock_state(self):
        np, t = self.np, self.run.timing
        if not self.timing_by_node:
            return None, "no rows in timing.csv"
        nodes = list(self.timing_by_node)
        fig, ax = self._figure("Genlock state per node", "run time (s)", "",
                               height=min(1.6 + 0.28 * len(nodes), 30))
        ax.grid(False)
        times, states = np.asarray(t["t_s"], dtype=float), t["genlock_state"]
        for row, node in enumerate(nodes):
            index = self.timing_by_node[node]
            index = index[np.argsort(times[index], kind="stable")]
            ts = times[index]
            step = float(np.median(np.diff(ts))) if len(ts) > 1 else 1.0
            ends = np.append(ts[1:], ts[-1] + step)
            start = 0
            for i in range(1, len(index) + 1):  # merge runs of one state into one bar
                if i == len(index) or states[index[i]] != states[index[start]]:
                    s = states[index[start]]
                    ax.broken_barh([(ts[start], ends[i - 1] - ts[start])], (row - 0.4, 0.8),
                                   color=STATE_COLOURS.get(s, "#7f7f7f"))
                    start = i
        ax.set_ylim(-0.6, len(nodes) - 0.4)
        ax.invert_yaxis()
        if len(nodes) <= 40:
            ax.set_yticks(range(len(nodes)), nodes)
        seen = sorted(set(states), key=lambda s: list(STATE_COLOURS).index(s)
                      if s in STATE_COLOURS else len(STATE_COLOURS))
        handles = [self.plt.Rectangle((0, 0), 1, 1, color=STATE_COLOURS.get(s, "#7f7f7f"))
                   for s in seen]
        ax.legend(handles, seen, fontsize="small", ncol=len(seen), loc="upper right")
        return fig, None

    def all(self):
        """[(id, title, figure or None, reason when None)] in report order."""
        specs = [
            ("frame_interval", "Frame interval", self.frame_interval),
            ("barrier_wait", "Barrier wait distribution",
             lambda: self.distribution("ms_barrier_wait", "Barrier wait per frame")),
            ("vsync_wait", "Vsync wait distribution",
             lambda: self.distribution("ms_vsync_wait", "Vsync wait per frame")),
            ("wake_error", "Wake-up error distribution",
             lambda: self.distribution("wake_error_us",
                                       "Wake-up error per frame (actual minus requested, "
                                       "late > 0)")),
            ("swap_skew", "Swap skew", self.swap_skew),
            ("barrier_latency", "Barrier latency", self.barrier_latency),
            ("clock_offset_error", "Clock offset error",
             lambda: self.timing_lines("clock_offset_error_us",
                                       "Clock offset error per node (against true time)")),
            ("genlock_phase_error", "Genlock phase error",
             lambda: self.timing_lines("genlock_phase_error_us",
                                       "Genlock phase error per node")),
            ("genlock_state", "Genlock state", self.genlock_state),
        ]
        return [(pid, title, *draw()) for pid, title, draw in specs]


def fmt(value, key=""):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "&ndash;"
    if isinstance(value, float):
        return f"{value:.2f}" if key.endswith("_us") else f"{value:.3f}"
    return html.escape(str(value))


def table(head, rows, numeric_from=1):
    out = ["<table><tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr>"]
    for row in rows:
        cells = "".join(f'<td class="num">{c}</td>' if i >= numeric_from else f"<td>{c}</td>"
                        for i, c in enumerate(row))
        out.append(f"<tr>{cells}</tr>")
    out.append("</table>")
    return "\n".join(out)


def stats_row(label, stats, key):
    return [label] + [fmt(stats.get(f), key) for f in ("p50", "p95", "p99", "max", "mean")]


STATS_HEAD = ["", "p50", "p95", "p99", "max", "mean"]
STYLE = """body{font-family:sans-serif;margin:2em;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em}
td,th{border:1px solid #ccc;padding:0.2em 0.6em}th{background:#f0f0f0}
td.num{text-align:right;font-variant-numeric:tabular-nums}
.bad{color:#b00;font-weight:bold}.note{color:#555;font-style:italic}
img{max-width:100%;border:1px solid #ddd}h3{margin-bottom:0.2em}"""


def render_html(run, plots):
    s, out = run.summary, []
    cluster = s["cluster"]
    out.append(f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">"
               f"<title>wallsync report: {html.escape(run.folder)}</title>"
               f"<style>{STYLE}</style></head><body>")
    out.append(f"<h1>wallsync run report</h1><p>Run folder <code>{html.escape(run.folder)}"
               f"</code>: {len(run.nodes)} nodes, {run.cluster_rows} frames released, "
               f"{run.frame_rows} node frames presented, {cluster['split_swaps']} split swaps, "
               f"{len(run.events)} events.</p>")
    if s.get("complete") is False:
        out.append('<p class="note">This run did not finish: its master stopped before the '
                   "end of the run, so the summary and the records are those it wrote up to its "
                   "last flush (at most a second before).</p>")
    if run.frame_rows == 0:
        out.append('<p class="note">This run is empty: frames.csv holds no frame records '
                   "(header only), so there is nothing to plot per frame.</p>")
    out.append("<h2>Nodes</h2>")
    rows = []
    for n in run.nodes:
        e = s["nodes"].get(n)
        if e is None:
            rows.append([html.escape(n), '<span class="bad">not in summary.json</span>', "", ""])
            continue
        status = html.escape(e["status"])
        rows.append([html.escape(n), status if e["status"] == "ok" else
                     f'<span class="bad">{status}</span>', fmt(e["frames_presented"]),
                     fmt(e["missed_retraces"])])
    out.append(table(["node", "status", "frames presented", "missed retraces"], rows, 2))
    metrics = []  # every {p50, ...} object, in the summary's order
    for e in s["nodes"].values():
        metrics += [k for k, v in e.items() if isinstance(v, dict) and "p50" in v
                    and k not in metrics]
    for m in metrics:
        out.append(f"<h3>{html.escape(METRIC_TITLES.get(m, m))} <code>{html.escape(m)}</code>"
                   "</h3>")
        out.append(table(["node"] + STATS_HEAD[1:],
                         [stats_row(html.escape(n), s["nodes"][n][m], m) for n in run.nodes
                          if isinstance(s["nodes"].get(n, {}).get(m), dict)]))
    out.append("<h2>Cluster</h2>")
    source = s.get("true_time_source")
    if source is not None:  # older summaries do not say
        mark = "" if source == "shared local clock" else ' class="bad"'
        out.append(f"<p{mark}>True present times (swap skew) are on: {html.escape(source)}.</p>")
    out.append(table(["metric"] + STATS_HEAD[1:],
                     [stats_row("swap skew (us)", cluster["swap_skew_us"], "_us"),
                      stats_row("barrier latency (us)", cluster["barrier_latency_us"], "_us")]))
    out.append(table(["frames", "split swaps"],
                     [[fmt(cluster.get("frames", run.cluster_rows)),
                       fmt(cluster["split_swaps"])]], 0))
    out.append(f"<h2>Events ({len(run.events)})</h2>")
    kinds = {}
    for e in run.events:
        kinds[e["kind"]] = kinds.get(e["kind"], 0) + 1
    if kinds:
        out.append("<p>" + ", ".join(f"{html.escape(k)}: {n}" for k, n in kinds.items()) + "</p>")
    if run.events:
        out.append(table(["frame", "node", "kind", "detail"],
                         [[fmt(e["frame"]), html.escape(e["node"] or "-"),
                           html.escape(e["kind"]), html.escape(e.get("detail") or "")]
                          for e in run.events[:MAX_LISTED_EVENTS]], 4))
        if len(run.events) > MAX_LISTED_EVENTS:
            out.append(f'<p class="note">{len(run.events) - MAX_LISTED_EVENTS} more events '
                       "in events.csv</p>")
    else:
        out.append('<p class="note">No events: no node was dropped, late or rejoined.</p>')
    out.append("<h2>Plots</h2>")
    for pid, title, png, why in plots:
        if png is None:
            out.append(f'<p class="note">{html.escape(title)}: not drawn, '
                       f"{html.escape(why)}.</p>")
            continue
        data = base64.b64encode(png).decode("ascii")
        out.append(f'<figure><img id="plot-{pid}" alt="{html.escape(title)}" '
                   f'src="data:image/png;base64,{data}"><figcaption>{html.escape(title)} '
                   f"(plots/{pid}.png)</figcaption></figure>")
    out.append("</body></html>\n")
    return "\n".join(out)


def write_file(path, data):
    """Writes path whole or not at all: a reader never sees half a file, and a
    failed write (disk full) leaves neither half a file nor path.tmp behind."""
    tmp = path + ".tmp"
    created = False
    try:
        try:
            os.remove(tmp)  # left by a killed report; opening it could block (a FIFO)
        except FileNotFoundError:
            pass
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666)
        created = True
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException as e:
        if created:
            try:
                os.remove(tmp)
            except OSError:
                pass  # the error that matters is the one being raised
        if isinstance(e, OSError):
            raise ReportFailure(f"cannot write {path}: {e.strerror}") from None
        raise


def make_report(folder):
    run = report_records.read_run(folder)
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np
    except ImportError as e:
        raise ReportFailure(f"/usr/bin/python3 cannot import matplotlib ({e}); "
                           "install the Debian package python3-matplotlib") from None
    plot_dir = os.path.join(folder, "plots")
    try:
        os.makedirs(plot_dir, exist_ok=True)
    except OSError as e:
        raise ReportFailure(f"cannot create {plot_dir}: {e.strerror}") from None
    plots = []
    for pid, title, fig, why in Plots(run, np, plt).all():
        png = None
        if fig is None:  # an earlier report's picture would contradict this one
            try:
                os.remove(os.path.join(plot_dir, pid + ".png"))
            except FileNotFoundError:
                pass
            except OSError as e:
                raise ReportFailure(f"cannot remove {plot_dir}/{pid}.png: {e.strerror}") from None
        else:
            fig.tight_layout()
            buffer = io.BytesIO()
            fig.savefig(buffer, format="png", dpi=100)
            plt.close(fig)
            png = buffer.getvalue()
            write_file(os.path.join(plot_dir, pid + ".png"), png)
        plots.append((pid, title, png, why))
    path = os.path.join(folder, "report.html")
    write_file(path, render_html(run, plots).encode("utf-8"))
    drawn = sum(p[2] is not None for p in plots)
    print(one_line(f"report: {path} ({drawn} plots, {len(run.nodes)} nodes, {run.cluster_rows} frames)"))


def one_line(message):
    """The message as one line: a newline or terminal escape in a folder or
    node name is shown escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(message))


def main(argv):
    if len(argv) != 2 or argv[1].startswith("-"):
        print(f"{PROG}: error: usage: plot_report.py DIR", file=sys.stderr)
        return 2
    try:
        make_report(argv[1].rstrip("/") or "/")
        return 0
    except InputError as e:
        print(one_line(e), file=sys.stderr)
        return 2
    except ReportFailure as e:
        print(one_line(f"{PROG}: error: {e}"), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: error: interrupted", file=sys.stderr)
        return 1
    except Exception as e:  # a bug: still one line, never a traceback
        print(one_line(f"{PROG}: error: internal error: {type(e).__name__}: {e}"),
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
