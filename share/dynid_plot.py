#!/usr/bin/python3
"""Draws the figures that dynid describes (src/plot/figure.cpp writes figures.json).

Usage: dynid_plot.py FIGURES.json OUT_DIR [--dpi N]

Each figure becomes OUT_DIR/<file>.png and OUT_DIR/<file>.svg, written atomically. Every panel,
series, box and letter label gets an SVG id (panel-P, series-P-S, box-P-B, letters-P-B) so that
tests and users can find them. Needs Debian's python3-matplotlib; nothing else.
"""
import json
import math
import os
import socket
import sys

import matplotlib

matplotlib.use("Agg")
matplotlib.rcParams["svg.hashsalt"] = "dynid"  # deterministic SVG ids
matplotlib.rcParams["svg.fonttype"] = "none"  # text stays text (searchable, small)
import matplotlib.pyplot as plt  # noqa: E402


def values(v):
    return [math.nan if x is None else x for x in v]


def draw_series(ax, p, s, j):
    x, y = values(s["x"]), values(s["y"])
    style = s.get("style", "line")
    marker = "o" if "markers" in style else None
    linestyle = "-" if "line" in style else "none"
    if s.get("yerr"):
        container = ax.errorbar(x, y, yerr=values(s["yerr"]), label=s["label"], marker=marker,
                                linestyle=linestyle, capsize=3, markersize=4)
        container.lines[0].set_gid(f"series-{p}-{j}")
    else:
        (line,) = ax.plot(x, y, label=s["label"], marker=marker, linestyle=linestyle,
                          markersize=3, linewidth=1.0)
        line.set_gid(f"series-{p}-{j}")


def draw_boxes(ax, p, boxes):
    data = [values(b["values"]) for b in boxes]
    result = ax.boxplot(data, labels=[b["label"] for b in boxes], patch_artist=True,
                        medianprops={"color": "black"})
    top = max((max(d) for d in data if d), default=0.0)
    bottom = min((min(d) for d in data if d), default=0.0)
    pad = 0.06 * (top - bottom if top > bottom else (abs(top) or 1.0))
    for j, (b, patch) in enumerate(zip(boxes, result["boxes"])):
        patch.set_gid(f"box-{p}-{j}")
        patch.set_facecolor("#c6dbef")
        if b.get("letters"):
            t = ax.text(j + 1, max(data[j]) + pad, b["letters"], ha="center", va="bottom",
                        fontsize=10, fontweight="bold")
            t.set_gid(f"letters-{p}-{j}")
    ax.set_ylim(bottom - pad, top + 4 * pad)


def draw(fig_spec, out_dir, dpi):
    panels = fig_spec["panels"]
    n = len(panels)
    cols = fig_spec.get("columns") or (1 if n == 1 else 2 if n <= 4 else 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.6 * rows), squeeze=False)
    for p, spec in enumerate(panels):
        ax = axes[p // cols][p % cols]
        ax.set_gid(f"panel-{p}")
        if spec["boxes"]:
            draw_boxes(ax, p, spec["boxes"])
        for j, s in enumerate(spec["series"]):
            draw_series(ax, p, s, j)
        ax.set_title(spec["title"], fontsize=10)
        ax.set_xlabel(spec["xlabel"])
        ax.set_ylabel(spec["ylabel"])
        if spec["logx"]:
            ax.set_xscale("log")
        if spec["logy"]:
            ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
        if len(spec["series"]) > 1:
            ax.legend(fontsize=8)
    for p in range(n, rows * cols):
        axes[p // cols][p % cols].set_visible(False)
    if fig_spec["title"]:
        fig.suptitle(fig_spec["title"])
    fig.tight_layout()
    for ext in ("png", "svg"):
        final = os.path.join(out_dir, f"{fig_spec['file']}.{ext}")
        # As dynid's atomic writer (src/core/atomic_file.cpp): a temporary named after host and
        # pid, so that dynid sweeps a killed writer's leftovers; fsync, rename; removed on error.
        host = socket.gethostname().replace(".", "_").replace("/", "_") or "host"
        tmp = os.path.join(out_dir, f".{fig_spec['file']}.{ext}.tmp.{host}.{os.getpid()}.0")
        try:
            with open(tmp, "wb") as f:
                fig.savefig(f, format=ext, dpi=dpi,
                            metadata={"Date": None} if ext == "svg" else None)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, final)
        except BaseException:
            if os.path.exists(tmp):
                os.remove(tmp)
            raise
    plt.close(fig)


def main(argv):
    if len(argv) < 3:
        sys.exit("usage: dynid_plot.py FIGURES.json OUT_DIR [--dpi N]")
    dpi = 110
    if "--dpi" in argv:
        dpi = int(argv[argv.index("--dpi") + 1])
    with open(argv[1], encoding="utf-8") as f:
        spec = json.load(f)
    for fig_spec in spec["figures"]:
        draw(fig_spec, argv[2], dpi)


if __name__ == "__main__":
    main(sys.argv)
