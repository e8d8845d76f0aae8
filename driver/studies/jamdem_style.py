"""How jamdem's figures are drawn to be printed (figures.py, bench/plot_accuracy.py,
bench/plot_performance.py): at the size they are printed (a page's text width, 6.4 in),
every text at least 8 pt there, no titles (the captions are in the docs beside each
figure), log axes labelled without collisions, and SVGs without a date or random ids, so
that the same numbers draw the same bytes."""
import matplotlib
from matplotlib.ticker import LogFormatterSciNotation, LogLocator, NullFormatter

WIDTH = 6.4  # inches: the printed width
DPI = 200

matplotlib.rcParams.update({
    "font.size": 9, "axes.labelsize": 9, "xtick.labelsize": 8, "ytick.labelsize": 8,
    "legend.fontsize": 8, "legend.title_fontsize": 8, "svg.hashsalt": "jamdem",
})


def log_ticks(axis):
    """Labels on a log axis that never collide: the decades, or 1, 2 and 5 times them when
    the axis spans less than two decades (matplotlib labels minor ticks then, too close
    together); minor ticks unlabelled."""
    axis.axes.autoscale_view()
    lo, hi = sorted(axis.get_view_interval())
    if lo > 0 and hi / lo < 100:
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(LogFormatterSciNotation(labelOnlyBase=False, minor_thresholds=(10, 10)))
    axis.set_minor_formatter(NullFormatter())


def panel(ax, letter):
    """The panel's letter, above its upper left corner (outside the data)."""
    ax.text(0.0, 1.02, f"({letter})", transform=ax.transAxes, ha="left", va="bottom")
