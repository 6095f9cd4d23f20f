#!/usr/bin/env python3
"""Pictures of the gas: one frame of an MD trajectory file (H5MD) as a PNG, or the whole
trajectory as an MP4.

    python3 scripts/snapshot.py FILE [--frame K] [--colour speed|density] [--grid G] [--flow]
                                [--slab Z0:Z1] [--movie] [--fps F] [--size W] [--dpi D]
                                [-o OUT] [--force]

FILE is a file written by `haff run` with an `[output.trajectory]` table (README, "Output: HDF5
in the H5MD 1.1 layout"): /particles/all/position/{value,step,time}, .../box/edges (fixed, or
time-dependent with one row per frame: box/edges/value), and, for
`--colour speed`, /particles/all/velocity/value. Reduced units: sigma = m = T(0) = 1, lengths in
sigma, times in sigma sqrt(m/T(0)).

What is drawn:
- Disks (d = 2) as circles of diameter sigma to scale, in data units, inside the periodic box
  (drawn as a frame); positions are wrapped into the box, and a disk that crosses an edge is
  drawn on both sides (its periodic copy), clipped to the box.
- Spheres (d = 3): by default the projection along z of every sphere (circles of diameter
  sigma at (x, y), drawn in order of increasing z, so the nearest to a viewer above the box is
  on top); with `--slab Z0:Z1` only the spheres whose centre has Z0 <= z < Z1 (z wrapped into
  the box). The title says which.
- `--colour speed` (default): c = |v| / v0, v0 = sqrt(2 T / m) with the frame's own kinetic
  temperature T = m sum |v|^2 / (d N) (the total momentum is zero to round-off in haff's runs);
  a fixed colour scale 0 <= c <= 2.5, so frames compare.
- `--colour density`: each particle coloured by the packing fraction of its cell on a coarse
  grid of G cells per axis (x, y and, for spheres, z) (`--grid`, default G = round((N/16)^(1/d)), between 2 and 64, about
  16 particles per cell), phi_cell = (particles in the cell) v_d (sigma/2)^d / (cell volume),
  v_d = pi (d = 2), 4 pi / 3 (d = 3); the colour bar states the grid. The scale runs from 0 to
  the frame's largest value, or to `--phi-max` (fixed, so frames compare).
- `--flow`: streamlines of the coarse-grained flow field over the disks: per cell of the same
  grid the particle count and momentum (x, y components of the drawn particles), each smoothed
  with a periodic Gaussian of one cell's standard deviation, u = momentum / count; line width
  and shade grow with |u|/v0, from light grey to black at |u| = 0.3 v0 (a fixed scale, so
  frames compare; the mean velocity of a homogeneous gas's cells is thermal noise, faint
  lines). Vortices show here, not in the speed colouring (thermal speeds dominate it).
- Title: the frame index (of the file's frames), the time t in sigma sqrt(m/T(0)), and, when
  the file has them at the frame's step, collisions per particle (2 x binary collisions / N) and
  tau (E 36) from /observables.

A picture also prints one line with the frame's time, collisions per particle, tau and the
homogeneity observables at its step (/observables/homogeneity/{density_rms,flow_energy_ratio}
and their ideal-gas values, when the file has them).

`--movie` writes every frame, in order, to an MP4 (matplotlib's FFMpegWriter, H.264, the ffmpeg
of Debian installed by ./scripts/setup), one video frame per file frame.

Errors name the flag, the value and the allowed range and exit with status 2; an existing OUT is
not replaced without `--force`. Default OUT: FILE's name with `_frame<K>_<colour>.png` or
`_<colour>.mp4`.
"""

import argparse
import math
import os
import shutil
import sys

import numpy as np

SPEED_MAX = 2.5  # top of the fixed colour scale of c = |v|/v0
HOMOGENEITY = tuple(f"homogeneity/{name}" for name in (
    "density_rms", "density_rms_ideal", "flow_energy_ratio", "flow_energy_ratio_ideal"))
FLOW_FULL = 0.3  # |u|/v0 at which a streamline is drawn black and widest


class UsageError(Exception):
    """A bad argument or input file: printed as `snapshot.py: error: ...`, exit status 2."""


def fail(message):
    raise UsageError(message)


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="snapshot.py",
        description="Draw a frame of an MD trajectory (H5MD) to PNG, or all frames to MP4.",
    )
    p.add_argument("file", metavar="FILE", help="H5MD trajectory file of `haff run`")
    p.add_argument("--frame", default=None,
                   help="frame index (0 .. frames-1; negative counts from the end; default -1, the last)")
    p.add_argument("--colour", "--color", dest="colour", default="speed",
                   help="speed (|v|/v0, needs velocities) or density (local packing fraction); default speed")
    p.add_argument("--grid", default=None,
                   help="cells per axis of the density grid (2 .. 256; default about 16 particles per cell)")
    p.add_argument("--phi-max", default=None,
                   help="top of the density colour scale (0 < PHI <= 1; default the frame's largest)")
    p.add_argument("--slab", default=None,
                   help="spheres only: draw the spheres with Z0 <= z < Z1, given as Z0:Z1 in sigma")
    p.add_argument("--flow", action="store_true",
                   help="overlay streamlines of the coarse-grained flow on the grid (needs velocities)")
    p.add_argument("--movie", action="store_true", help="write every frame to an MP4 instead")
    p.add_argument("--fps", default="10", help="frames per second of the movie (1 .. 120; default 10)")
    p.add_argument("--dpi", default="100", help="resolution (20 .. 600; default 100)")
    p.add_argument("--size", default="6",
                   help="figure width in inches (2 .. 40; default 6)")
    p.add_argument("-o", "--output", default=None, help="output file (.png, or .mp4 with --movie)")
    p.add_argument("--force", action="store_true", help="replace an existing output file")
    return p.parse_args(argv)


def parse_int(flag, text, lo, hi):
    try:
        value = int(text)
    except ValueError:
        fail(f"{flag} {text!r}: not an integer; allowed: {lo} .. {hi}")
    if not lo <= value <= hi:
        fail(f"{flag} {value}: allowed: {lo} .. {hi}")
    return value


def parse_float(flag, text, lo, hi):
    try:
        value = float(text)
    except ValueError:
        fail(f"{flag} {text!r}: not a number; allowed: {lo} .. {hi}")
    if not (math.isfinite(value) and lo <= value <= hi):
        fail(f"{flag} {text}: allowed: {lo} .. {hi}")
    return value


class Trajectory:
    """The frames of /particles/all of one file (read lazily, one frame at a time)."""

    def __init__(self, path):
        import h5py

        if not os.path.isfile(path):
            fail(f"FILE {path!r}: no such file")
        try:
            self.h5 = h5py.File(path, "r")
        except OSError as e:
            fail(f"FILE {path!r}: not an HDF5 file ({e})")
        self.path = path
        group = self.h5.get("particles/all")
        if group is None:
            fail(f"FILE {path!r}: no /particles/all group: not a trajectory file "
                 "(MD runs write one with an [output.trajectory] table)")
        self.group = group
        self.position = self.dataset("position/value")
        if self.position.ndim != 3 or self.position.shape[2] not in (2, 3):
            fail(f"FILE {path!r}: /particles/all/position/value has shape "
                 f"{self.position.shape}; expected (frames, N, 2 or 3)")
        self.frames, self.n, self.dim = self.position.shape
        self.edges = self.box_edges()
        if self.dim not in (2, 3) or self.edges.size != self.dim:
            fail(f"FILE {path!r}: /particles/all/position/value has shape {self.position.shape} "
                 f"and box/edges {self.edges.size} values; expected (frames, N, 2 or 3) and as many edges")
        self.step = np.asarray(self.dataset("position/step")[()]).reshape(-1)
        self.time = np.asarray(self.dataset("position/time")[()], dtype=float).reshape(-1)
        if self.step.size != self.frames or self.time.size != self.frames:
            fail(f"FILE {path!r}: position/step and position/time have {self.step.size} and "
                 f"{self.time.size} entries for {self.frames} frames")
        self.velocity = group.get("velocity/value")
        self.observables = {}
        for name in ("collisions_per_particle", "tau", *HOMOGENEITY):
            obs = self.h5.get(f"observables/{name}")
            if obs is not None and "step" in obs and "value" in obs:
                self.observables[name] = (np.asarray(obs["step"][()]).reshape(-1),
                                          np.asarray(obs["value"][()], dtype=float).reshape(-1))

    def box_edges(self):
        """The box: `box/edges` either fixed, f64 (d,), or a time-dependent element whose
        `value` has one row per frame (haff writes the same edges in every row). A box that
        changes between frames is refused."""
        node = self.group.get("box/edges")
        if node is None:
            fail(f"FILE {self.path!r}: dataset /particles/all/box/edges is missing")
        if isinstance(node, type(self.group)):  # a group: the time-dependent form
            rows = node.get("value")
            if rows is None:
                fail(f"FILE {self.path!r}: dataset /particles/all/box/edges/value is missing")
            rows = np.asarray(rows[()], dtype=float).reshape(-1, self.dim)
            if rows.shape[0] == 0:
                fail(f"FILE {self.path!r}: /particles/all/box/edges/value has no rows")
            if not np.all(rows == rows[0]):
                fail(f"FILE {self.path!r}: the box changes between frames "
                     "(/particles/all/box/edges/value); snapshot.py draws fixed boxes only")
            return rows[0]
        return np.asarray(node[()], dtype=float).reshape(-1)

    def dataset(self, name):
        d = self.group.get(name)
        if d is None:
            fail(f"FILE {self.path!r}: dataset /particles/all/{name} is missing")
        return d

    def positions(self, k):
        """Positions of frame k, wrapped into [0, L) per axis."""
        x = np.asarray(self.position[k], dtype=float)
        x = np.mod(x, self.edges)
        return np.where(x >= self.edges, x - self.edges, x)  # mod can round up to L

    def velocities(self, k):
        if self.velocity is None:
            fail(f"--colour speed: FILE {self.path!r} has no /particles/all/velocity/value "
                 "(run with [output.trajectory] velocity = true, or use --colour density)")
        return np.asarray(self.velocity[k], dtype=float)

    def observable_at(self, name, k):
        """The observable's value at frame k's step, or None."""
        if name not in self.observables:
            return None
        steps, values = self.observables[name]
        hit = np.nonzero(steps == self.step[k])[0]
        return float(values[hit[0]]) if hit.size else None


def default_grid(n, dim):
    return int(min(64, max(2, round((n / 16.0) ** (1.0 / dim)))))


def local_packing_fraction(x, edges, grid, dim):
    """Per particle: the packing fraction of its cell on a grid of `grid` cells per axis."""
    cell = np.minimum((x / edges * grid).astype(np.int64), grid - 1)
    flat = np.ravel_multi_index(tuple(cell.T), (grid,) * dim)
    counts = np.bincount(flat, minlength=grid ** dim)
    v_particle = math.pi / 4.0 if dim == 2 else math.pi / 6.0  # v_d (sigma/2)^d, sigma = 1
    cell_volume = float(np.prod(edges / grid))
    return counts[flat] * v_particle / cell_volume


def frame_values(traj, k, colour, grid):
    x = traj.positions(k)
    if colour == "speed":
        v = traj.velocities(k)
        temperature = float(np.sum(v * v)) / (traj.dim * traj.n)  # m = 1
        if not (math.isfinite(temperature) and temperature > 0.0):
            fail(f"--colour speed: frame {k} has kinetic temperature {temperature}: "
                 "no speed scale (use --colour density)")
        v0 = math.sqrt(2.0 * temperature)
        return x, np.linalg.norm(v, axis=1) / v0
    return x, local_packing_fraction(x, traj.edges, grid, traj.dim)


def title_of(traj, k, slab, shown):
    parts = [f"frame {k}", f"t = {traj.time[k]:.4g} $\\sigma\\sqrt{{m/T(0)}}$"]
    cpp = traj.observable_at("collisions_per_particle", k)
    if cpp is not None:
        parts.append(f"{cpp:.4g} collisions/particle")
    tau = traj.observable_at("tau", k)
    if tau is not None:
        parts.append(f"$\\tau$ = {tau:.4g}")
    line1 = ", ".join(parts)
    kind = "disks" if traj.dim == 2 else "spheres"
    box = " x ".join(f"{e:.4g}" for e in traj.edges)
    if traj.dim == 2:
        line2 = f"N = {traj.n} {kind}, box {box} $\\sigma$"
    elif slab is None:
        line2 = f"N = {traj.n} {kind}, box {box} $\\sigma$, projection along z (all)"
    else:
        line2 = (f"{shown} of N = {traj.n} {kind}, box {box} $\\sigma$, "
                 f"slab {slab[0]:g} <= z < {slab[1]:g}")
    return line1 + "\n" + line2


class Figure:
    """One matplotlib figure with the box; `draw(k)` replaces the particles."""

    def __init__(self, traj, colour, grid, slab, size, dpi, flow=False, phi_max=None):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib import colors

        self.plt = plt
        self.traj, self.colour, self.grid, self.slab = traj, colour, grid, slab
        self.flow = flow
        self.phi_max = phi_max
        # Streamline shades: light grey (weak flow) to black (|u| >= FLOW_FULL v0).
        self.greys = colors.LinearSegmentedColormap.from_list("flow", ["0.75", "0.0"])
        lx, ly = traj.edges[0], traj.edges[1]
        # Axes of the box's aspect ratio: 0.7 in left of it for the y labels, the colour bar
        # (0.15 in) 0.15 in right of it and 0.8 in for its labels; 0.5 in below for the x
        # labels and 0.6 in above for the two-line title (0.75 in for three lines, with
        # --flow). Even pixel counts (H.264 needs them).
        ax_w = max(size - 1.8, 0.2)
        ax_h = ax_w * ly / lx
        width_px = 2 * max(1, round(size * dpi / 2))
        height_px = 2 * max(1, round((ax_h + 0.5 + (0.75 if flow else 0.6)) * dpi / 2))
        # (+ a quarter pixel: the canvas truncates width x dpi to whole pixels)
        fig_w, fig_h = (width_px + 0.25) / dpi, (height_px + 0.25) / dpi
        self.fig = plt.figure(figsize=(fig_w, fig_h), dpi=dpi)
        bottom = 0.5 / fig_h
        self.ax = self.fig.add_axes([0.7 / fig_w, bottom, ax_w / fig_w, ax_h / fig_h])
        self.cax = self.fig.add_axes([(0.85 + ax_w) / fig_w, bottom, 0.15 / fig_w, ax_h / fig_h])
        if colour == "speed":
            self.cmap = matplotlib.colormaps["viridis"]
            self.norm = colors.Normalize(0.0, SPEED_MAX)
            label = "$c = |v|/v_0$, $v_0 = \\sqrt{2T/m}$ of the frame"
        else:
            self.cmap = matplotlib.colormaps["plasma"]
            self.norm = None  # set per frame in draw()
            cells = " x ".join([str(grid)] * traj.dim)
            side = " x ".join(f"{e / grid:.3g}" for e in traj.edges)
            label = f"local packing fraction, grid {cells} cells of {side} $\\sigma$"
        self.label = label
        self.colourbar = None
        self.artists = []

    def draw(self, k):
        from matplotlib.collections import EllipseCollection
        from matplotlib.patches import Rectangle
        from matplotlib import cm, colors

        traj, ax = self.traj, self.ax
        for a in self.artists:
            a.remove()
        self.artists = []
        x, values = frame_values(traj, k, self.colour, self.grid)
        keep = np.ones(traj.n, dtype=bool)
        if traj.dim == 3:
            z = x[:, 2]
            if self.slab is not None:
                keep = (z >= self.slab[0]) & (z < self.slab[1])
        idx = np.nonzero(keep)[0]
        if traj.dim == 3:
            idx = idx[np.argsort(x[idx, 2], kind="stable")]
        xy, val = x[idx, :2], values[idx]
        # Periodic copies of the disks that cross an edge (radius 1/2), clipped to the box.
        lx, ly = traj.edges[0], traj.edges[1]
        near_x = (xy[:, 0] < 0.5) | (xy[:, 0] > lx - 0.5)
        near_y = (xy[:, 1] < 0.5) | (xy[:, 1] > ly - 0.5)
        pts, vals = [xy], [val]
        for sx, sy, sel in ((1, 0, near_x), (0, 1, near_y), (1, 1, near_x & near_y)):
            if not sel.any():
                continue
            c = xy[sel].copy()
            if sx:
                c[:, 0] += np.where(c[:, 0] < 0.5, lx, -lx)
            if sy:
                c[:, 1] += np.where(c[:, 1] < 0.5, ly, -ly)
            pts.append(c)
            vals.append(val[sel])
        pts, vals = np.concatenate(pts), np.concatenate(vals)
        if self.colour == "density":
            top = max(float(values.max()) if values.size else 0.0, 1e-12)
            if self.phi_max is not None:
                top = self.phi_max
            self.norm = colors.Normalize(0.0, top)
        ones = np.ones(len(pts))
        disks = EllipseCollection(ones, ones, np.zeros(len(pts)), units="xy", offsets=pts,
                                  offset_transform=ax.transData, cmap=self.cmap, norm=self.norm,
                                  linewidths=0)
        disks.set_array(vals)
        ax.add_collection(disks)
        clip = Rectangle((0, 0), lx, ly, transform=ax.transData, facecolor="none")
        disks.set_clip_path(clip)
        frame = Rectangle((0, 0), lx, ly, fill=False, edgecolor="black", linewidth=1.2, zorder=5,
                          clip_on=False)
        ax.add_patch(frame)
        self.artists = [disks, frame]
        title = title_of(traj, k, self.slab, len(idx))
        if self.flow:
            self.artists.extend(self.streamlines(k, x, idx))
            title += (f"\nlines: flow on the {self.grid} x {self.grid} grid, black at "
                      f"|u| = {FLOW_FULL:g} $v_0$")
        ax.set_xlim(0, lx)
        ax.set_ylim(0, ly)
        ax.set_aspect("equal")
        ax.set_xlabel("x / $\\sigma$")
        ax.set_ylabel("y / $\\sigma$")
        for spine in ax.spines.values():
            spine.set_visible(False)
        ax.set_title(title, fontsize=9)
        mappable = cm.ScalarMappable(norm=self.norm, cmap=self.cmap)
        if self.colourbar is None:
            self.colourbar = self.fig.colorbar(mappable, cax=self.cax)
            self.colourbar.set_label(self.label, fontsize=8)
        else:
            self.colourbar.update_normal(mappable)
        return len(pts)

    def streamlines(self, k, x, idx):
        """Streamlines of the coarse-grained flow of the drawn particles (x, y components):
        per cell of the G x G grid the particle count n and momentum p, both smoothed with a
        periodic Gaussian of one cell's standard deviation (by FFT), u = p / n; shade and width
        grow with |u| / v0 up to FLOW_FULL (fixed, so frames compare: in a homogeneous gas the
        lines are faint, the thermal noise of the cell means). Returns the artists added."""
        traj, g = self.traj, self.grid
        v = traj.velocities(k)
        v0 = math.sqrt(2.0 * float(np.sum(v * v)) / (traj.dim * traj.n))
        lx, ly = traj.edges[0], traj.edges[1]
        cx = np.minimum((x[idx, 0] / lx * g).astype(np.int64), g - 1)
        cy = np.minimum((x[idx, 1] / ly * g).astype(np.int64), g - 1)
        flat = cy * g + cx  # row = y, column = x (streamplot's layout)
        q = np.fft.fftfreq(g)
        kernel = np.exp(-2.0 * math.pi ** 2 * (q[:, None] ** 2 + q[None, :] ** 2))

        def smooth(weights):
            a = np.bincount(flat, weights=weights, minlength=g * g).reshape(g, g)
            return np.real(np.fft.ifft2(np.fft.fft2(a) * kernel))

        n = smooth(None)
        n_floor = max(1e-3 * float(n.mean()), 1e-12)
        ux = smooth(v[idx, 0]) / np.maximum(n, n_floor) / v0
        uy = smooth(v[idx, 1]) / np.maximum(n, n_floor) / v0
        speed = np.hypot(ux, uy)
        strength = np.minimum(speed / FLOW_FULL, 1.0)
        widths = 0.3 + 1.2 * strength
        centres_x = (np.arange(g) + 0.5) / g * lx
        centres_y = (np.arange(g) + 0.5) / g * ly
        before_c, before_p = list(self.ax.collections), list(self.ax.patches)
        self.ax.streamplot(centres_x, centres_y, ux, uy, density=1.2, color=strength,
                           cmap=self.greys, norm=self.plt.Normalize(0.0, 1.0), linewidth=widths,
                           arrowsize=0.7, zorder=6)
        return ([c for c in self.ax.collections if c not in before_c]
                + [p for p in self.ax.patches if p not in before_p])

    def box_pixels(self):
        """Pixel coordinates (from the image's top-left corner) of the box corners (0, 0) and
        (Lx, Ly): written into the PNG's text chunks for tests and other tools."""
        self.fig.canvas.draw()
        h = self.fig.canvas.get_width_height()[1]
        (x0, y0), (x1, y1) = self.ax.transData.transform([(0, 0), tuple(self.traj.edges[:2])])
        return x0, h - y0, x1, h - y1


def indicators(traj, k):
    """One line: the frame's time, collisions per particle, tau and, if the file has them at
    the frame's step, the homogeneity observables with their ratios to the ideal-gas values."""
    line = f"frame {k}: t = {traj.time[k]:.6g}"
    for name, label in (("collisions_per_particle", "collisions per particle"), ("tau", "tau")):
        value = traj.observable_at(name, k)
        if value is not None:
            line += f", {label} = {value:.6g}"
    h = [traj.observable_at(name, k) for name in HOMOGENEITY]
    if all(value is not None for value in h):
        line += (f", density_rms = {h[0]:.4g} ({h[0] / h[1]:.3g} x ideal {h[1]:.4g}), "
                 f"flow_energy_ratio = {h[2]:.4g} ({h[2] / h[3]:.3g} x ideal {h[3]:.4g})")
    return line


def default_output(path, k, colour, movie):
    stem = os.path.splitext(path)[0]
    return f"{stem}_{colour}.mp4" if movie else f"{stem}_frame{k}_{colour}.png"


def main(argv):
    args = parse_args(argv)
    colour = args.colour
    if colour not in ("speed", "density"):
        fail(f"--colour {colour!r}: allowed: speed, density")
    dpi = parse_int("--dpi", args.dpi, 20, 600)
    size = parse_float("--size", args.size, 2.0, 40.0)
    fps = parse_int("--fps", args.fps, 1, 120)
    traj = Trajectory(args.file)
    if traj.frames == 0:
        fail(f"FILE {args.file!r}: the trajectory has no frames")
    grid = (parse_int("--grid", args.grid, 2, 256) if args.grid is not None
            else default_grid(traj.n, traj.dim))
    phi_max = None
    if args.phi_max is not None:
        if colour != "density":
            fail(f"--phi-max {args.phi_max}: only with --colour density")
        phi_max = parse_float("--phi-max", args.phi_max, 1e-9, 1.0)
    slab = None
    if args.slab is not None:
        if traj.dim != 3:
            fail(f"--slab {args.slab!r}: only for spheres (d = 3); this file has d = {traj.dim}")
        lz = traj.edges[2]
        bits = args.slab.split(":")
        if len(bits) != 2:
            fail(f"--slab {args.slab!r}: expected Z0:Z1 with 0 <= Z0 < Z1 <= {lz:g}")
        z0 = parse_float("--slab Z0", bits[0], 0.0, lz)
        z1 = parse_float("--slab Z1", bits[1], 0.0, lz)
        if not z0 < z1:
            fail(f"--slab {args.slab!r}: expected Z0:Z1 with 0 <= Z0 < Z1 <= {lz:g}")
        slab = (z0, z1)
    if colour == "speed" and traj.velocity is None:
        traj.velocities(0)  # fails naming the missing dataset
    if args.flow and traj.velocity is None:
        fail(f"--flow: FILE {args.file!r} has no /particles/all/velocity/value "
             "(run with [output.trajectory] velocity = true)")
    if args.movie:
        if args.frame is not None:
            fail(f"--frame {args.frame}: not with --movie (the movie has every frame)")
        k = None
    else:
        try:
            k = int(args.frame if args.frame is not None else -1)
        except ValueError:
            fail(f"--frame {args.frame!r}: not an integer; allowed: 0 .. {traj.frames - 1} "
                 f"(or -{traj.frames} .. -1 from the end; the file has {traj.frames} frames)")
        if not -traj.frames <= k < traj.frames:
            fail(f"--frame {k}: allowed: 0 .. {traj.frames - 1} (or -{traj.frames} .. -1 from "
                 f"the end; the file has {traj.frames} frames)")
        k %= traj.frames
    out = args.output or default_output(args.file, k, colour, args.movie)
    want = ".mp4" if args.movie else ".png"
    if not out.lower().endswith(want):
        fail(f"-o {out!r}: must end in {want}" + (" with --movie" if args.movie else ""))
    if os.path.exists(out) and not args.force:
        fail(f"-o {out!r}: exists; not replaced without --force")
    if args.movie and shutil.which("ffmpeg") is None:
        fail("--movie: ffmpeg not found on PATH (run ./scripts/setup)")

    fig = Figure(traj, colour, grid, slab, size, dpi, args.flow, phi_max)
    tmp = out + ".partial" + want
    if args.movie:
        from matplotlib.animation import FFMpegWriter

        writer = FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
        try:
            with writer.saving(fig.fig, tmp, dpi):
                for j in range(traj.frames):
                    fig.draw(j)
                    writer.grab_frame()
            os.replace(tmp, out)
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
        print(f"snapshot.py: wrote {out}: {traj.frames} frames at {fps} fps")
    else:
        drawn = fig.draw(k)
        x0, y0, x1, y1 = fig.box_pixels()
        meta = {"haff:box_pixels": f"{x0:.3f} {y0:.3f} {x1:.3f} {y1:.3f}",
                "haff:frame": str(k), "haff:drawn_circles": str(drawn)}
        try:
            fig.fig.savefig(tmp, dpi=dpi, metadata=meta)
            os.replace(tmp, out)
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
        print(f"snapshot.py: wrote {out}: frame {k} of {traj.frames}, {drawn} circles")
        print(indicators(traj, k))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except UsageError as e:
        print(f"snapshot.py: error: {e}", file=sys.stderr)
        sys.exit(2)
