"""Shared helpers of the figure scripts: find a run's analysis files, read CSV/JSON, label curves.

Only reading and drawing happens here; every number comes from `rodpile analyze` (see
docs/analysis.md for the files and their columns). Run with Debian's /usr/bin/python3.
"""
import argparse
import csv
import json
import math
import os
import sys
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_csv(path):
    """Columns of a CSV file as a dict name -> list of floats (non-numbers become nan)."""
    cols = {}
    with open(path, newline="") as f:
        rd = csv.DictReader(f)
        for name in rd.fieldnames or []:
            cols[name] = []
        for row in rd:
            for k, v in row.items():
                try:
                    cols[k].append(float(v))
                except (TypeError, ValueError):
                    cols[k].append(math.nan)
    return cols


def read_csv_rows(path):
    """Rows of a CSV file as a list of dicts name -> text (for tables that mix numbers and flags,
    such as the sweep aggregates f_vs_mu.csv and mu_c.csv); convert cells with num()."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def num(s):
    """A CSV cell as a float; nan for an empty, missing (None) or non-numeric cell."""
    try:
        return float(s)
    except (TypeError, ValueError):
        return math.nan


def read_json(path):
    with open(path) as f:
        return json.load(f)


def analysis_root(d):
    """The analysis directory of a run: d itself, or d/analysis."""
    if os.path.isdir(os.path.join(d, "analysis")):
        return os.path.join(d, "analysis")
    return d


def frame_dirs(d, need=None):
    """Frame sub-directories (those holding a summary.json, and `need` if given) of an analysis
    root, ordered by time."""
    root = analysis_root(d)
    out = []
    for name in sorted(os.listdir(root)):
        p = os.path.join(root, name)
        if os.path.isfile(os.path.join(p, "summary.json")) and (need is None or os.path.isfile(os.path.join(p, need))):
            out.append((read_json(os.path.join(p, "summary.json")).get("time", math.nan), p))
    out.sort(key=lambda tp: (math.isnan(tp[0]), tp[0]))
    return [p for _, p in out]


def find_frame(d, frame=None, time=None, need=None):
    """Directory with one frame's files.

    d may itself be a frame directory (it holds `need`), a run's analysis dir or a run dir.
    frame: sub-directory name (e.g. "settled", "final"); time: pick the frame nearest that time.
    """
    if need and os.path.isfile(os.path.join(d, need)) and frame is None and time is None:
        return d
    root = analysis_root(d)
    if frame is not None:
        p = os.path.join(root, frame)
        if os.path.isdir(p):
            return p
        sys.exit(f"{d}: no frame '{frame}' (have: {', '.join(os.path.basename(q) for q in frame_dirs(d))})")
    frames = frame_dirs(d, need)
    if not frames:
        if need and os.path.isfile(os.path.join(root, need)):
            return root
        sys.exit(f"{d}: no analysed frames")
    if time is None:
        return frames[-1]
    best = min(frames, key=lambda p: abs(read_json(os.path.join(p, "summary.json")).get("time", math.inf) - time))
    return best


def meta(d):
    """meta.json of the run (empty dict if absent)."""
    for p in (os.path.join(analysis_root(d), "meta.json"), os.path.join(d, "meta.json")):
        if os.path.isfile(p):
            return read_json(p)
    return {}


def label(d, explicit=None, keys=("l", "mu", "phi0")):
    """Legend text from meta.json: 'l=40 mu=0.1 ...', or the directory name."""
    if explicit:
        return explicit
    m = meta(d)
    parts = []
    for k in keys:
        v = m.get(k)
        if v is None or (isinstance(v, float) and math.isnan(v)):
            continue
        sym = {"l": "ℓ", "mu": "μ", "phi0": "φ₀"}.get(k, k)
        parts.append(f"{sym}={v:g}")
    return " ".join(parts) if parts else os.path.basename(os.path.normpath(d))


def parser(description, default_out):
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("dirs", nargs="+", help="run dirs or analysis dirs (several: overlaid)")
    ap.add_argument("-o", "--out", default=default_out, help="output PNG (default %(default)s)")
    ap.add_argument("--labels", nargs="*", help="legend labels, one per dir")
    ap.add_argument("--dpi", type=int, default=150)
    return ap


def sweep_args(description, default_png):
    """Command line of the sweep figures, AGG_DIR [--out PNG]: returns (agg_dir, out), out being
    AGG_DIR/default_png unless --out names another file."""
    ap = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("agg_dir")
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    return a.agg_dir, a.out or os.path.join(a.agg_dir, default_png)


def labels_for(args, keys=("l", "mu", "phi0")):
    labs = args.labels or []
    return [label(d, labs[k] if k < len(labs) else None, keys) for k, d in enumerate(args.dirs)]


def save(fig, out, dpi):
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    print(out)


def frame_time(fd):
    """Time [tau] of a frame directory (from its summary.json), NaN if unknown."""
    p = os.path.join(fd, "summary.json")
    return read_json(p).get("time", math.nan) if os.path.isfile(p) else math.nan


def frame_label(fd):
    """'t = 300 τ (t000300)' for a frame directory; the name alone when the time is unknown."""
    t = frame_time(fd)
    name = os.path.basename(os.path.normpath(fd))
    return name if math.isnan(t) else f"t = {t:g} τ ({name})"


def floor_z(d):
    """Floor height z0 of a run (meta.json), 0 when unknown: side views plot h = z - z0."""
    z0 = meta(d).get("z0")
    return z0 if isinstance(z0, (int, float)) and not math.isnan(z0) else 0.0


def side_view_figure(dirs, ranges, panel_width=5.0):
    """One panel per run for y-z side views, sized so that the panels keep the data's aspect
    ratio (y horizontal, h vertical) instead of leaving empty bands around a flat heap.
    ranges: (y extent, h extent) of every panel."""
    n = len(dirs)
    aspect = max((h / y for y, h in ranges if y > 0), default=1.0)
    height = min(max(panel_width * aspect + 2.0, 3.2), 9.0)
    return plt.subplots(1, n, figsize=(panel_width * n + 1.0, height), squeeze=False)


def marker_size(n):
    """Scatter marker area for n rod centres: visible for a few hundred, fine for 10^5."""
    return max(0.5, min(12.0, 4000.0 / max(n, 1)))


def title(fig_or_ax, text):
    """Title naming the paper figure ("Fig. 4 (paper): ..."), on a figure or an axis."""
    if hasattr(fig_or_ax, "suptitle"):
        # Wrap to the figure width (about 10 characters per inch at 11 pt) so nothing is clipped.
        width = max(20, int(fig_or_ax.get_figwidth() * 10))
        fig_or_ax.suptitle(textwrap.fill(text, width), fontsize=11)
    else:
        fig_or_ax.set_title(text, fontsize=10)
