#!/usr/bin/python3
"""Runs a plot script of jamdem and checks every figure it saves for what a paper's
figure must not have (issue 17, "Plots fit to print"):

  - text smaller than MIN_POINTS at the figure's own size (tick labels, legends, notes);
  - a title or suptitle (the captions are in the docs beside each figure), except with
    --allow-title, and never one that begins with "Fig.";
  - tick labels of one axis that overlap one another;
  - annotations (fig.text, ax.text, ax.annotate) that overlap one another;
  - a legend inside the axes that covers a data point of its axes;
  - a text that goes off the figure.

usage: /usr/bin/python3 tests/figure_checks.py [--allow-title] [--require-all TEXT]...
           [--require-any TEXT]... [--forbid REGEX]... -- SCRIPT ARG...

--require-all TEXT: every figure has a text containing TEXT; --require-any TEXT: some
figure has; --forbid REGEX: no text of any figure matches (e.g. '(?<!\\)\bphi\b', a
"phi" spelled out rather than written $\phi$). The script runs as __main__ with its arguments;
each Figure.savefig is checked before it writes. Prints every problem and exits 1 if there
is one (or if the script saved no figure).
"""
import re
import runpy
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.figure  # noqa: E402
from matplotlib.legend import Legend  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.text import Annotation, Text  # noqa: E402

MIN_POINTS = 8.0


def texts_of(fig):
    """Every visible, non-empty Text of the figure, with where it belongs."""
    hidden = set()  # the tick labels of an axes drawn without its axes (set_axis_off)
    for ax in all_axes(fig):
        for axis in (ax.xaxis, ax.yaxis):
            if not ax.axison:
                hidden |= {id(t) for t in axis.findobj(Text)}
                continue
            drawn = {id(t) for t in axis._update_ticks()}  # the ticks inside the view, which are drawn
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                if id(tick) not in drawn:
                    hidden |= {id(tick.label1), id(tick.label2)}
    out = []
    for t in fig.findobj(Text):
        if t.get_visible() and t.get_text().strip() and id(t) not in hidden:
            out.append(t)
    return out


def all_axes(fig):
    """The figure's axes and their insets."""
    out = []
    for ax in fig.axes:
        out += [ax] + [c for c in ax.child_axes if c not in out]
    return out


def overlap(a, b, slack=0.5):
    return (a.x0 + slack < b.x1 and b.x0 + slack < a.x1 and
            a.y0 + slack < b.y1 and b.y0 + slack < a.y1)


def check(fig, name, opts, seen):
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    problems = []
    texts = texts_of(fig)
    shown = {id(t) for t in texts}
    fig_box = fig.bbox
    strings = [t.get_text() for t in texts]
    seen.append(strings)
    for t in texts:
        if t.get_fontsize() < MIN_POINTS - 1e-9:
            problems.append("%s: text %r at %.1f pt (< %g)" % (name, t.get_text(), t.get_fontsize(), MIN_POINTS))
        e = t.get_window_extent(r)
        if e.x0 < fig_box.x0 - 1 or e.x1 > fig_box.x1 + 1 or e.y0 < fig_box.y0 - 1 or e.y1 > fig_box.y1 + 1:
            problems.append("%s: text %r goes off the figure" % (name, t.get_text()))
    titles = [fig._suptitle] if fig._suptitle is not None else []
    for ax in all_axes(fig):
        titles += [ax.title, ax._left_title, ax._right_title]
    for t in titles:
        s = t.get_text().strip() if t is not None and t.get_visible() else ""
        if not s:
            continue
        if s.startswith("Fig."):
            problems.append("%s: title %r names a figure number (the caption is in the docs)" % (name, s))
        elif not opts["allow_title"]:
            problems.append("%s: title %r (the caption is in the docs)" % (name, s))
    for ax in all_axes(fig):
        for axis in ((ax.xaxis, ax.yaxis) if ax.axison else ()):
            boxes = []
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                for lab in (tick.label1, tick.label2):
                    if id(lab) in shown:
                        boxes.append((lab.get_text(), lab.get_window_extent(r)))
            for i in range(len(boxes)):
                for j in range(i + 1, len(boxes)):
                    if overlap(boxes[i][1], boxes[j][1]):
                        problems.append("%s: tick labels %r and %r overlap" % (name, boxes[i][0], boxes[j][0]))
        notes = [t for t in ax.texts if t.get_visible() and t.get_text().strip()]
        for i in range(len(notes)):
            for j in range(i + 1, len(notes)):
                if overlap(notes[i].get_window_extent(r), notes[j].get_window_extent(r)):
                    problems.append("%s: texts %r and %r overlap" % (name, notes[i].get_text(), notes[j].get_text()))
        for leg in [c for c in ax.get_children() if isinstance(c, Legend)]:
            box = leg.get_window_extent(r)
            for t in notes:
                if overlap(box, t.get_window_extent(r)):
                    problems.append("%s: the legend covers the text %r" % (name, t.get_text()))
            for line in ax.get_lines():
                if not line.get_visible():
                    continue
                xy = line.get_xydata()
                if len(xy) == 0:
                    continue
                pts = ax.transData.transform(xy)
                inside = ((pts[:, 0] > box.x0) & (pts[:, 0] < box.x1) &
                          (pts[:, 1] > box.y0) & (pts[:, 1] < box.y1))
                if line.get_marker() not in (None, "None", "", " ") and inside.any():
                    problems.append("%s: the legend covers a data point of %r" % (name, line.get_label()))
    for ax in fig.axes:
        for ins in ax.child_axes:
            box = ins.get_tightbbox(r)
            for line in ax.get_lines():
                xy = line.get_xydata()
                if not line.get_visible() or len(xy) == 0 or line.get_marker() in (None, "None", "", " "):
                    continue
                pts = ax.transData.transform(xy)
                if ((pts[:, 0] > box.x0) & (pts[:, 0] < box.x1) & (pts[:, 1] > box.y0) & (pts[:, 1] < box.y1)).any():
                    problems.append("%s: an inset covers a data point of %r" % (name, line.get_label()))
    fig_notes = [t for t in fig.texts if t.get_visible() and t.get_text().strip()]
    every = texts  # a note of the figure overlaps no other text: labels, ticks, legends
    for i in range(len(fig_notes)):
        for j in range(len(every)):
            if every[j] is not fig_notes[i] and overlap(fig_notes[i].get_window_extent(r),
                                                        every[j].get_window_extent(r)):
                problems.append("%s: texts %r and %r overlap" % (name, fig_notes[i].get_text(), every[j].get_text()))
    for want in opts["require_all"]:
        if not any(want in s for s in strings):
            problems.append("%s: no text contains %r" % (name, want))
    for bad in opts["forbid"]:
        for s in strings:
            if re.search(bad, s):
                problems.append("%s: text %r contains %r" % (name, s, bad))
    return problems


def main(argv):
    opts = {"allow_title": False, "require_all": [], "require_any": [], "forbid": []}
    k = 0
    while k < len(argv) and argv[k] != "--":
        a = argv[k]
        if a == "--allow-title":
            opts["allow_title"] = True
            k += 1
        elif a in ("--require-all", "--require-any", "--forbid") and k + 1 < len(argv):
            opts[a[2:].replace("-", "_")].append(argv[k + 1])
            k += 2
        else:
            sys.exit(__doc__)
    if k + 1 >= len(argv):
        sys.exit(__doc__)
    script, args = argv[k + 1], argv[k + 2:]
    problems, seen, names = [], [], []
    save = matplotlib.figure.Figure.savefig

    def checked(fig, fname, *a, **kw):
        name = str(getattr(fname, "name", fname))
        names.append(name)
        problems.extend(check(fig, name, opts, seen))
        return save(fig, fname, *a, **kw)

    matplotlib.figure.Figure.savefig = checked
    sys.argv = [script] + args
    sys.path.insert(0, __import__("os").path.dirname(__import__("os").path.abspath(script)))
    try:
        runpy.run_path(script, run_name="__main__")
    except SystemExit as e:
        if e.code not in (None, 0):
            print("figure_checks: %s exited with %r" % (script, e.code))
            return 1
    if not names:
        problems.append("%s saved no figure" % script)
    for want in opts["require_any"]:
        if not any(want in s for strings in seen for s in strings):
            problems.append("no figure has a text containing %r" % want)
    for p in problems:
        print("figure_checks: " + p)
    print("figure_checks: %d figures checked, %d problems" % (len(names), len(problems)))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
