"""segforce beside LIGGGHTS 3.8 on one state (validation item 7): profiles, lid, contacts, F_seg.

Usage: python compare.py WORK OUT      (or: python compare.py --replot OUT, the figure again
from OUT/comparison.json)

WORK holds `segforce/` (the segforce run, resumed to its end from the exported checkpoint) and
`liggghts/` (export.json, LIGGGHTS's dumps and series.txt). Both codes' packing fraction,
velocity, contacts per particle and lid height come from their particle frames through the
same functions below; the contact pressure comes from segforce's own profiles and from
LIGGGHTS's per-atom pair stress, binned by centre and smoothed as segforce smooths its
profiles; F_seg from each code's tether force, −F_spring − m g_z, averaged the same way.
Writes OUT/comparison.json and OUT/side-by-side.png and .svg.
"""

import base64
import csv
import glob
import json
import math
import os
import re
import sys

import numpy as np

BLOCKS = 10


def block_mean(values):
    """Mean and its error from BLOCKS consecutive blocks (correlated samples)."""
    v = np.asarray(values, dtype=float)
    blocks = np.array([b.mean(axis=0) for b in np.array_split(v, BLOCKS)])
    return v.mean(axis=0), blocks.std(axis=0, ddof=1) / math.sqrt(BLOCKS)


def read_vtp(path):
    """The arrays of a segforce particle snapshot (VTK inline binary, UInt32 headers)."""
    text = open(path).read()
    kinds = {"Float64": "<f8", "UInt32": "<u4", "Int32": "<i4"}
    arrays = {}
    pattern = r'<DataArray type="(\w+)" Name="(\w+)" NumberOfComponents="(\d+)"[^>]*format="binary">\s*([^<]*)</DataArray>'
    for kind, name, components, body in re.findall(pattern, text):
        raw = base64.b64decode(body.strip())
        values = np.frombuffer(raw[4:], dtype=kinds[kind])
        arrays[name] = values.reshape(-1, int(components)) if int(components) > 1 else values
    time = float(re.search(r"segforce particles at t = (\S+) s", text).group(1))
    return time, arrays


def segforce_frames(run, t0, t1):
    """segforce's frames in [t0, t1]: (time, position, velocity, radius, free, top wall)."""
    frames = []
    for path in sorted(glob.glob(os.path.join(run, "snapshots", "*", "particles_*.vtp"))
                       + glob.glob(os.path.join(run, "snapshots", "particles_*.vtp"))):
        time, a = read_vtp(path)
        if not t0 - 1e-9 <= time <= t1 + 1e-9:
            continue
        x = a["points"]
        free = a["type"] != 1
        wall = ~free
        top = wall & (x[:, 2] > np.median(x[:, 2]))
        frames.append((time, x, a["velocity"], a["radius"], free, top, None))
    return sorted(frames, key=lambda f: f[0])


def liggghts_frames(work, export, t0, t1):
    """LIGGGHTS's dumps in [t0, t1], with the pair stress × volume of each atom."""
    frames = []
    lid_types = export["controlled_lid_types"]
    for path in glob.glob(os.path.join(work, "liggghts", "dump", "particles.*.txt")):
        with open(path) as f:
            lines = f.read().splitlines()
        step = int(lines[1])
        time = export["start_time"] + (step - export["start_step"]) * export["time_step"]
        if not t0 - 1e-9 <= time <= t1 + 1e-9:
            continue
        header = lines[8].split()[2:]
        table = np.loadtxt(lines[9:])
        col = {name: k for k, name in enumerate(header)}
        x = table[:, [col["x"], col["y"], col["z"]]]
        v = table[:, [col["vx"], col["vy"], col["vz"]]]
        kind = table[:, col["type"]].astype(int)
        free = kind == 1
        top = np.isin(kind, lid_types)
        stress = table[:, [col[f"c_stress[{k}]"] for k in (1, 2, 3)]]
        frames.append((time, x, v, table[:, col["radius"]], free, top, stress))
    return sorted(frames, key=lambda f: f[0])


def frame_profiles(frames, edges, area):
    """Per frame and bin: packing fraction, mean vx, and (LIGGGHTS's frames) the contact
    pressure and the contact σ_zz."""
    width = np.diff(edges)
    phi, u, pressure, zz = [], [], [], []
    for _, x, v, r, free, _, stress in frames:
        which = np.digitize(x[free, 2], edges) - 1
        inside = (which >= 0) & (which < len(width))
        volume = 4.0 / 3.0 * math.pi * r[free] ** 3
        count = np.bincount(which[inside], minlength=len(width))
        phi.append(np.bincount(which[inside], volume[inside], len(width)) / (area * width))
        sum_u = np.bincount(which[inside], v[free, 0][inside], len(width))
        u.append(np.where(count > 0, sum_u / np.maximum(count, 1), np.nan))
        if stress is not None:
            trace = stress[free].sum(axis=1)
            pressure.append(-np.bincount(which[inside], trace[inside], len(width)) / (3.0 * area * width))
            zz.append(-np.bincount(which[inside], stress[free, 2][inside], len(width)) / (area * width))
    if not pressure:
        return np.array(phi), np.array(u), None, None
    return np.array(phi), np.array(u), np.array(pressure), np.array(zz)


def smoothed(values, bins):
    """segforce's smoothing of its profiles: a centred moving average over `bins` bins."""
    half = bins // 2
    out = np.full_like(values, np.nan)
    for k in range(half, values.shape[-1] - half):
        out[..., k] = values[..., k - half:k + half + 1].mean(axis=-1)
    return out


def contacts_per_particle(frames, lo, hi, every=10):
    """Mean number of touching neighbours of a free particle (walls count), over frames."""
    box = np.asarray(hi) - np.asarray(lo)
    values = []
    for _, x, _, r, free, _, _ in frames[::every]:
        touching = 0
        for start in range(0, len(x), 400):
            rows = slice(start, start + 400)
            d = x[rows, None, :] - x[None, :, :]
            for k in (0, 1):
                d[..., k] -= box[k] * np.round(d[..., k] / box[k])
            dist = np.sqrt((d * d).sum(axis=2))
            reach = r[rows, None] + r[None, :]
            touch = (dist < reach) & (dist > 0)
            touching += touch[free[rows]].sum()
        values.append(touching / free.sum())
    return block_mean(values) if len(values) >= BLOCKS else (np.mean(values), np.std(values) / math.sqrt(len(values)))


def lid_height(frames, z_bottom):
    return block_mean([x[top, 2].mean() - z_bottom for _, x, _, _, _, top, _ in frames])


def segregation_force(times, spring, mass, g_z, t0, t1):
    keep = (times >= t0 - 1e-9) & (times <= t1 + 1e-9)
    return block_mean(-spring[keep] - mass * g_z)


def main(work, out):
    export = json.load(open(os.path.join(work, "liggghts", "export.json")))["export"]
    run = os.path.join(work, "segforce")
    summary = json.load(open(os.path.join(run, "summary.json")))
    t0 = max(summary["window"]["start"], export["start_time"])
    t1 = summary["window"]["end"]
    z_bottom, d = export["z_bottom"], export["diameter"]
    lo, hi = export["box_lo"], export["box_hi"]
    area = (hi[0] - lo[0]) * (hi[1] - lo[1])
    g_z = export["gravity"][2]

    with open(os.path.join(run, "profiles.csv")) as f:
        rows = list(csv.DictReader(f))
    # segforce's profile heights are the box's z, the bottom wall's plane at z_bottom.
    z = np.array([float(r["z"]) for r in rows])
    in_bed = np.array([r["in_bed"] == "1" for r in rows])
    width = summary["averaging"]["bin_width"]
    moving = re.search(r"moving average over (\d+) bins", summary["averaging"]["smoothing"])
    if not moving and summary["averaging"]["smoothing"] != "none":
        sys.exit(f"segforce's profiles are smoothed by {summary['averaging']['smoothing']!r}: "
                 "compare.py smooths LIGGGHTS's alike only for a moving average or none")
    smoothing = int(moving.group(1)) if moving else 1
    edges = np.append(z - width / 2, z[-1] + width / 2)
    contact = lambda r, k: float(r[f"stress_contact_{k}"])
    seg_p = np.array([(contact(r, "xx") + contact(r, "yy") + contact(r, "zz")) / 3 for r in rows])
    seg_p_err = np.array([float(r["pressure_stderr"] or "nan") for r in rows])

    seg = segforce_frames(run, t0, t1)
    lig = liggghts_frames(work, export, t0, t1)
    if len(seg) < BLOCKS or len(lig) < BLOCKS:
        sys.exit(f"too few frames in [{t0}, {t1}] s: segforce {len(seg)}, LIGGGHTS {len(lig)}")
    profiles = {}
    for name, frames in (("segforce", seg), ("liggghts", lig)):
        phi, u, p, zz = frame_profiles(frames, edges, area)
        profiles[name] = {"phi": block_mean(phi), "u": block_mean(u)}
        if p is not None:
            profiles[name]["p"] = block_mean(smoothed(p, smoothing))
            profiles[name]["zz"] = block_mean(smoothed(zz, smoothing))
    # segforce's own contact stress (its profiles hold no error of σ_zz alone: p's is given).
    profiles["segforce"]["p"] = (seg_p, seg_p_err)
    profiles["segforce"]["zz"] = (np.array([contact(r, "zz") for r in rows]), seg_p_err)

    # The bulk: at least 5 d from either wall, as the μ(I) entry takes it.
    depth = export["depth"]
    bulk = in_bed & (z - z_bottom >= 5 * d) & (z - z_bottom <= depth - 5 * d)

    def relative(quantity):
        a, ea = profiles["segforce"][quantity]
        b, eb = profiles["liggghts"][quantity]
        rel = (a[bulk] - b[bulk]) / np.abs(b[bulk])
        sigma = np.sqrt(ea[bulk] ** 2 + eb[bulk] ** 2)
        chi2 = float(np.nanmean(((a[bulk] - b[bulk]) / sigma) ** 2))
        return {
            "max_rel_dev": float(np.nanmax(np.abs(rel))),
            "mean_rel_dev": float(np.nanmean(rel)),
            "chi2_per_bin": chi2,
            "bins": int(bulk.sum()),
        }

    if not export["controlled_lid_types"]:
        sys.exit("the exported run has no lid held at P0: compare.py compares lids")
    lid = {name: lid_height(frames, z_bottom) for name, frames in (("segforce", seg), ("liggghts", lig))}
    contacts = {name: contacts_per_particle(frames, lo, hi) for name, frames in (("segforce", seg), ("liggghts", lig))}

    with open(os.path.join(run, "intruder.csv")) as f:
        table = list(csv.DictReader(f))
    series = np.loadtxt(os.path.join(work, "liggghts", "series.txt"), comments="#")
    forces = []
    # Each code's F_seg(t) of every intruder, on that code's sample times, for their mean.
    series_of = {"segforce": [], "liggghts": []}
    for k, intruder in enumerate(export["intruders"]):
        mine = [r for r in table if int(r["intruder"]) == intruder["intruder"]]
        t_s = np.array([float(r["time"]) for r in mine])
        f_s = np.array([float(r["spring_force"]) for r in mine])
        t_l = export["start_time"] + (series[:, 0] - export["start_step"]) * export["time_step"]
        f_l = series[:, 1 + k]
        a = segregation_force(t_s, f_s, intruder["mass"], g_z, t0, t1)
        b = segregation_force(t_l, f_l, intruder["mass"], g_z, t0, t1)
        for name, t, f in (("segforce", t_s, f_s), ("liggghts", t_l, f_l)):
            keep = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
            series_of[name].append(-f[keep] - intruder["mass"] * g_z)
        own = summary["intruders"][intruder["intruder"]]["segregation_force"]
        own_value = own["value"] if summary["schema_version"] >= 3 else own["mean"]
        forces.append({
            "intruder": intruder["intruder"],
            "segforce": [float(a[0]), float(a[1])],
            "segforce_own_estimate": [own_value, own["stderr"]],
            "liggghts": [float(b[0]), float(b[1])],
            "difference_sigma": float((a[0] - b[0]) / math.hypot(a[1], b[1])),
        })
    # The intruders of one bed share its fluctuations: the error of their mean comes from the
    # blocks of the mean series, not from their own errors as if independent.
    mean_force = {}
    for name, series_list in series_of.items():
        length = min(len(x) for x in series_list)
        mean, error = block_mean(np.mean([x[:length] for x in series_list], axis=0))
        mean_force[name] = [float(mean), float(error)]

    result = {
        "case": "validation/liggghts/scenario.toml: R = 2 controlled-velocity flow, P0 = 1000 Pa, "
                "γ̇0 = 30 1/s, C0h/γ̇0 = 2, g = 9.81 m/s², 15 d × 10 d × 30 d, three intruders",
        "window": [t0, t1],
        "frames": {"segforce": len(seg), "liggghts": len(lig)},
        "bulk_bins": "bins at least 5 d from either wall",
        "packing_fraction": relative("phi"),
        "velocity_x": relative("u"),
        "pressure": relative("p"),
        "stress_zz": relative("zz"),
        "lid_height": {name: [float(v[0]), float(v[1])] for name, v in lid.items()},
        "contacts_per_particle": {name: [float(v[0]), float(v[1])] for name, v in contacts.items()},
        "segregation_force": forces,
        "segregation_force_mean": mean_force,
        "profiles": {
            "z_above_bottom_wall": (z - z_bottom).tolist(),
            "diameter": d,
            "bulk": [bool(b) for b in bulk],
            **{f"{name}_{q}{part}": [None if not np.isfinite(v) else float(v)
                                     for v in profiles[name][q][k]]
               for name in profiles for q in ("phi", "u", "p", "zz")
               for k, part in ((0, ""), (1, "_stderr"))},
        },
    }
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "comparison.json"), "w") as f:
        json.dump(result, f, indent=1)
        f.write("\n")
    plot(result, out)


def plot(result, out):
    """side-by-side.png and .svg from comparison.json's numbers: the bulk profiles of both
    codes with their errors, and each intruder's F_seg."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    profiles = result["profiles"]
    column = lambda key: np.array([np.nan if v is None else v for v in profiles[key]])
    z, d = column("z_above_bottom_wall"), profiles["diameter"]
    bulk = np.array(profiles["bulk"])
    names = {"segforce": "segforce", "liggghts": "LIGGGHTS 3.8"}
    fig, axes = plt.subplots(1, 4, figsize=(13, 4.2), sharey=False)
    labels = {"phi": r"$\varphi$", "u": r"$u$ [m/s]", "p": r"contact pressure $p$ [Pa]"}
    for ax, q in zip(axes, ("phi", "u", "p")):
        for name, style in (("segforce", "-"), ("liggghts", "--")):
            ax.errorbar(column(f"{name}_{q}")[bulk], z[bulk] / d,
                        xerr=column(f"{name}_{q}_stderr")[bulk], fmt=style, label=names[name],
                        capsize=0, lw=1.2)
        ax.set_xlabel(labels[q])
        ax.grid(alpha=0.15)
    axes[0].set_ylabel(r"$z/d$ above the bottom wall")
    f = result["segregation_force"]
    k = np.arange(len(f))
    for name, shift, marker in (("segforce", -0.12, "o"), ("liggghts", 0.12, "s")):
        axes[3].errorbar([v[name][0] for v in f], k + shift, xerr=[v[name][1] for v in f],
                         fmt=marker, capsize=0, label=names[name])
    axes[3].set_yticks(k, [f"intruder {v['intruder']}" for v in f])
    axes[3].set_ylim(-0.6, len(f) - 0.4)
    axes[3].set_xlabel(r"$F_\mathrm{seg}$ [N]")
    axes[3].grid(alpha=0.15)
    # One legend for the figure, above the panels, clear of every curve.
    handles, legend_labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, legend_labels, loc="upper center", ncol=2, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    for extension in ("png", "svg"):
        fig.savefig(os.path.join(out, f"side-by-side.{extension}"), dpi=150)


if __name__ == "__main__":
    if sys.argv[1] == "--replot":
        # The figure again from a comparison.json of this format: python3 compare.py --replot DIR
        plot(json.load(open(os.path.join(sys.argv[2], "comparison.json"))), sys.argv[2])
    else:
        main(sys.argv[1], sys.argv[2])
