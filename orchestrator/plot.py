"""Plots of a run (matplotlib, no display needed)."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .metrics import tracking_errors  # noqa: E402


def plot_tracking(recorder, tracking, path, title=None):
    """One panel per tracking pair: the error against time. Returns the path written."""
    errors = tracking_errors(recorder, tracking)
    if not errors:
        return None
    t = recorder.column("time")
    fig, axes = plt.subplots(len(errors), 1, sharex=True, figsize=(8, 2.2 * len(errors) + 0.8),
                             squeeze=False)
    for ax, pair, (name, e) in zip(axes[:, 0], tracking, errors.items()):
        ax.plot(t, e, lw=0.9)
        ax.set_ylabel(f"{name} [{pair.display_unit}]")
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title or "tracking error (desired - actual)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
