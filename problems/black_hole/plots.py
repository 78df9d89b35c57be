"""Figures of the black-hole problem (the paper's Figs. 5-6 and the shock history).

Every function takes one run's Dataset or several as ``{label: Dataset}`` (e.g.
one per method, so Fig. 6 compares them at once), returns the matplotlib Figure
and, given ``path``, saves it. matplotlib is imported only when a figure is drawn.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _runs(runs) -> dict:
    return dict(runs) if isinstance(runs, dict) else {runs.attrs.get("method", "run"): runs}


def _pyplot():
    import matplotlib  # noqa: PLC0415

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            import matplotlib.pyplot as plt  # noqa: PLC0415
        except ImportError:  # pragma: no cover
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt  # noqa: PLC0415
    else:
        import matplotlib.pyplot as plt  # noqa: PLC0415
    return plt


def _finish(fig, path):
    if path is not None:
        fig.savefig(Path(path), dpi=130, bbox_inches="tight")
    return fig


def _radius(ds, k):
    x = ds["position"][k].values
    return np.hypot(x[:, 0], x[:, 1])


def _fluid(ds, k):
    """Present, non-buffer particles of snapshot k."""
    present = np.isfinite(ds["density"][k].values)
    if "particle_kind" in ds:
        present &= ds["particle_kind"][k].values == 0
    return present


def pre_shock_index(ds) -> int:
    """The last snapshot before a shock is detected (the first one if there is none)."""
    found = np.nonzero(np.isfinite(ds["shock_radius"].values))[0]
    return int(max(found[0] - 1, 0)) if found.size else 0


def averaging_window(ds, fraction: float = 1.0 / 3.0) -> np.ndarray:
    t = ds["time"].values
    return np.nonzero(t >= t[-1] - fraction * (t[-1] - t[0]))[0]


def plot_particles(ds, indices=None, path=None, max_radius=None, label=None):
    """Fig. 5: particles coloured by log10 surface density, pre-shock (a) and post-shock (b).

    ``indices`` default: :func:`pre_shock_index` and the last snapshot. The circle
    marks the analytic shock radius, the dashed ones r_absorb and r_b.
    """
    plt = _pyplot()
    from matplotlib.colors import LogNorm  # noqa: PLC0415

    indices = (pre_shock_index(ds), ds.sizes["time"] - 1) if indices is None else tuple(indices)
    r_b = float(ds["radius_edge"].values[-1])
    r_a = float(ds["radius_edge"].values[0])
    r_s = float(ds["analytic_shock_radius"])
    lim = max_radius or 1.05 * r_b
    rho_all = np.concatenate([ds["density"][k].values[_fluid(ds, k)] for k in indices])
    norm = LogNorm(vmin=max(np.nanmin(rho_all), 1e-3 * np.nanmax(rho_all)), vmax=np.nanmax(rho_all))
    fig, axes = plt.subplots(1, len(indices), figsize=(5.2 * len(indices), 5.0), squeeze=False,
                             constrained_layout=True)
    n_points = max(int(_fluid(ds, k).sum()) for k in indices)
    size = float(np.clip(4e3 / max(n_points, 1), 0.3, 6.0))
    for letter, ax, k in zip("abcdefgh", axes[0], indices):
        keep = _fluid(ds, k)
        x = ds["position"][k].values[keep]
        sc = ax.scatter(x[:, 0], x[:, 1], c=ds["density"][k].values[keep], s=size, cmap="viridis",
                        norm=norm, linewidths=0, rasterized=True)
        for radius, style in ((r_s, "-"), (r_a, "--"), (r_b, "--")):
            if np.isfinite(radius):
                ax.add_patch(plt.Circle((0, 0), radius, fill=False, color="tab:red" if style == "-" else "0.5",
                                        ls=style, lw=0.8))
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_xlabel("x [r_g]")
        ax.set_ylabel("y [r_g]")
        shocked = np.isfinite(float(ds["shock_radius"][k].values))
        phase = "post-shock" if shocked and k > 0 else ("initial" if k == 0 else "pre-shock")
        ax.set_title(f"({letter}) {phase}, t = {float(ds['time'][k]):.0f}, {int(keep.sum())} particles")
    fig.colorbar(sc, ax=axes[0].tolist(), label="surface density", shrink=0.85)
    fig.suptitle(f"black hole accretion: {label or ds.attrs.get('method', '')} "
                 f"(red: analytic shock r = {r_s:.2f})")
    return _finish(fig, path)


def plot_profiles(runs, path=None, fraction: float = 1.0 / 3.0, particles: bool = True):
    """Fig. 6: specific angular momentum (a) and radial Mach number (b) against r.

    Lines: the bin profiles averaged over the last ``fraction`` of each run; dots:
    the particles of the last snapshot; black: the analytic solution.
    """
    plt = _pyplot()
    runs = _runs(runs)
    fig, (ax_l, ax_m) = plt.subplots(1, 2, figsize=(11, 4.3), constrained_layout=True)
    first = next(iter(runs.values()))
    ra = first["analytic_radius"].values
    ax_l.plot(ra, first["analytic_angular_momentum"].values, "k-", lw=1.2, label="analytic")
    ax_m.plot(ra, first["analytic_mach"].values, "k-", lw=1.2, label="analytic")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for colour, (label, ds) in zip(colours, runs.items()):
        window = averaging_window(ds, fraction)
        rc = ds["radius"].values
        with np.errstate(all="ignore"):
            lam = np.nanmean(ds["angular_momentum_profile"].values[window], axis=0)
            mach = np.nanmean(ds["mach_profile"].values[window], axis=0)
        if particles:
            k = ds.sizes["time"] - 1
            keep = _fluid(ds, k)
            r = _radius(ds, k)[keep]
            ax_l.plot(r, ds["specific_angular_momentum"][k].values[keep], ".", ms=1.0, color=colour, alpha=0.25,
                      rasterized=True)
            ax_m.plot(r, ds["radial_mach"][k].values[keep], ".", ms=1.0, color=colour, alpha=0.25, rasterized=True)
        t0, t1 = float(ds["time"][window[0]]), float(ds["time"][window[-1]])
        ax_l.plot(rc, lam, "o-", ms=3, color=colour, label=f"{label} (mean t = {t0:.0f}-{t1:.0f})")
        ax_m.plot(rc, mach, "o-", ms=3, color=colour, label=label)
    lam0 = float(np.nanmean(first["analytic_angular_momentum"].values))
    ax_l.axhspan(0.98 * lam0, 1.02 * lam0, color="0.85", zorder=0, label="injected +-2 %")
    ax_l.set_ylim(0.6 * lam0, 1.3 * lam0)
    ax_m.set_yscale("log")
    ax_m.set_ylim(0.05, 20)
    ax_m.axhline(1.0, color="0.6", lw=0.6)
    r_b = float(first["radius_edge"].values[-1])
    for ax, title in ((ax_l, "(a) specific angular momentum"), (ax_m, "(b) radial Mach number")):
        ax.set_xlabel("r [r_g]")
        ax.set_xlim(0, 1.02 * r_b)
        ax.set_title(title)
        ax.legend(fontsize=7)
    ax_l.set_ylabel("lambda = x v_y - y v_x")
    ax_m.set_ylabel("M = v_in / a")
    return _finish(fig, path)


def plot_shock_radius(runs, path=None, fraction: float = 1.0 / 3.0):
    """Measured shock radius against time, with the analytic radius +-10 % and the
    averaging window (the last ``fraction`` of the run) shaded; below it, where the runs
    have it, the largest post-shock azimuthal mode amplitude (log scale)."""
    plt = _pyplot()
    runs = _runs(runs)
    colour = {label: f"C{i}" for i, label in enumerate(runs)}
    modes = [label for label, ds in runs.items()
             if "azimuthal_mode_amplitude" in ds and np.isfinite(ds["azimuthal_mode_amplitude"].values).any()]
    if modes:
        fig, (ax, low) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, constrained_layout=True,
                                      gridspec_kw={"height_ratios": (2, 1)})
        for label in modes:
            ds = runs[label]
            low.semilogy(ds["time"].values, np.nanmax(ds["azimuthal_mode_amplitude"].values, axis=1),
                         "o-", ms=2.5, color=colour[label], label=label)
        low.set_ylabel("max_k A_k (k = 1-4; n-4n\nin a sector of 2 pi / n)")
        low.set_xlabel("t [r_g / c]")
    else:
        fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    first = next(iter(runs.values()))
    r_s = float(first["analytic_shock_radius"])
    ax.axhspan(0.9 * r_s, 1.1 * r_s, color="0.88", label="analytic +-10 %")
    ax.axhline(r_s, color="k", lw=1, label=f"analytic r_s = {r_s:.2f}")
    for label, ds in runs.items():
        t = ds["time"].values
        ax.plot(t, ds["shock_radius"].values, "o-", ms=2.5, color=colour[label], label=label)
        window = averaging_window(ds, fraction)
        ax.axvspan(t[window[0]], t[-1], color="tab:blue", alpha=0.05)
    if not modes:
        ax.set_xlabel("t [r_g / c]")
    ax.set_ylabel("shock radius [r_g]")
    top = max([3 * r_s] + [float(np.nanmax(ds["shock_radius"].values)) for ds in runs.values()
                           if np.isfinite(ds["shock_radius"].values).any()])
    ax.set_ylim(0, 1.05 * top)
    ax.legend(fontsize=8)
    ax.set_title("measured shock radius (M = 1 crossing of the azimuthal mean)")
    return _finish(fig, path)


def save_figures(runs, directory, prefix: str = "black_hole") -> list[Path]:
    """Write the three figures as PNG files into ``directory``; returns their paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    runs = _runs(runs)
    paths = []
    for label, ds in runs.items():
        path = directory / f"{prefix}_particles_{label}.png"
        plot_particles(ds, path=path, label=label)
        paths.append(path)
    paths.append(directory / f"{prefix}_profiles.png")
    plot_profiles(runs, path=paths[-1])
    paths.append(directory / f"{prefix}_shock_radius.png")
    plot_shock_radius(runs, path=paths[-1])
    import matplotlib.pyplot as plt  # noqa: PLC0415

    plt.close("all")
    return paths
