"""B-PV1: penumbra pv and solarfactors (pvfactors) on the Tucson tracker year, side by side.

Run by scripts/bench/pv.sh inside its virtual environment. For each row count: the
middle row's hourly front and back incident irradiance from both, with the isotropic
sky (pvfactors' IsotropicOrdered) and the Perez sky (pvlib's pvfactors_timeseries,
HybridPerezOrdered), penumbra with pvfactors' ground cut at ±100 m and with the ground
without end; the largest differences and both tools' wall and CPU times and largest
resident memory, run alternately (penumbra, solarfactors, penumbra: the faster penumbra
run is kept).

Every run is a child process of its own (solarfactors too: this script re-runs itself
with --child), so that its largest resident set is its own (os.wait4), not the largest
of everything run before it. penumbra always computes the whole year. solarfactors
computes the whole year in one process up to --full-max rows; above that in chunks of
at most --chunk steps, one process per chunk (an 11-row year holds about 4 GB at once);
from --subset-min rows on (a 31-row year takes hours) on every --stride-th hour of the
year only (a stride coprime with 24 visits every hour of the day and every season,
nights included in their share), its year time being that subset's time times
8760 / subset size, and the table says so.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import pandas as pd


def wait_child(cmd, **kw):
    """Run cmd; its wall time (s), CPU time (s) and largest resident set (MiB).

    The resident set is GNU time's (%M) of the program itself: the rusage that os.wait4
    gives also counts this Python process's pages, which the child holds between fork
    and exec."""
    rss_file = os.path.join(tempfile.gettempdir(), f"pv-bench-rss-{os.getpid()}")
    t0 = time.perf_counter()
    p = subprocess.Popen(["/usr/bin/time", "-f", "%M", "-o", rss_file] + cmd, **kw)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        raise SystemExit(f"error: {' '.join(cmd)} exited with {code}")
    with open(rss_file) as f:
        rss_kib = float(f.read().split()[-1])
    return wall, ru.ru_utime + ru.ru_stime, rss_kib / 1024.0


def run_penumbra(exe, array, series, row, out):
    wall, cpu, rss = wait_child([exe, "pv", array, series, "--rows", str(row), "-o", out],
                                stderr=subprocess.DEVNULL)
    return pd.read_csv(out), wall, cpu, rss


def write_array(path, n, sky, truncated):
    a = {
        "penumbra_pv": 1,
        "rows": {"count": n, "width": 2.0, "height": 1.5, "gcr": 0.3, "axis_azimuth": 0},
        "mounting": {"type": "tracker"},
        "ground": {"albedo": 0.2,
                   "extent": {"type": "truncated", "from": -100, "to": 100} if truncated
                   else {"type": "infinite"}},
        "modules": {"reflectance_front": 0.03, "reflectance_back": 0.05},
        "sky": {"model": "isotropic"} if sky == "isotropic"
        else {"model": "perez", "horizon_band": 15.0},
    }
    with open(path, "w") as f:
        json.dump(a, f)


def solarfactors_child(tucson, n, sky, picks, out):
    """The child: solarfactors on the steps `picks` of the year; writes front, back and
    the time of the call alone (imports and reading the input excluded)."""
    from pvfactors.irradiance import IsotropicOrdered
    from pvfactors.run import run_timeseries_engine
    from pvlib.bifacial.pvfactors import pvfactors_timeseries
    df = read_tucson(tucson).iloc[picks]
    mid = n // 2
    p0, t0 = time.process_time(), time.perf_counter()
    if sky == "isotropic":
        def report(pvarray):
            r = pvarray.ts_pvrows[mid]
            return {"front": r.front.get_param_weighted("qinc"),
                    "back": r.back.get_param_weighted("qinc")}
        rep = run_timeseries_engine(
            report, {"n_pvrows": n, "axis_azimuth": 0, "pvrow_height": 1.5,
                     "pvrow_width": 2.0, "gcr": 0.3},
            df.index, df.dni.values, df.dhi.values, df.solar_zenith.values,
            df.solar_azimuth.values, df.surface_tilt.values, df.surface_azimuth.values,
            0.2, cls_irradiance=IsotropicOrdered,
            irradiance_model_params={"rho_front": 0.03, "rho_back": 0.05})
        front, back = np.asarray(rep["front"]), np.asarray(rep["back"])
    else:
        f, b, _, _ = pvfactors_timeseries(
            df.solar_azimuth, df.solar_zenith, df.surface_azimuth, df.surface_tilt, 0,
            df.index, df.dni, df.dhi, 0.3, 1.5, 2.0, 0.2, n_pvrows=n,
            index_observed_pvrow=mid)
        front, back = np.asarray(f), np.asarray(b)
    np.savez(out, front=front, back=back,
             call=np.array([time.perf_counter() - t0, time.process_time() - p0]))


def run_solarfactors(a, n, sky, picks):
    """solarfactors on `picks` in chunks, one process each: front, back, call wall and
    CPU time summed over the chunks, largest resident set of any chunk."""
    front, back, wall, cpu, rss = [], [], 0.0, 0.0, 0.0
    chunk = len(picks) if n <= a.full_max else a.chunk
    for s in range(0, len(picks), chunk):
        part = os.path.join(a.work, "sf_part.npz")
        idx = os.path.join(a.work, "sf_picks.npy")
        np.save(idx, picks[s:s + chunk])
        _, _, r = wait_child([sys.executable, __file__, "--child", a.tucson, str(n), sky,
                              idx, part])
        z = np.load(part)
        front.append(z["front"])
        back.append(z["back"])
        wall += float(z["call"][0])
        cpu += float(z["call"][1])
        rss = max(rss, r)
    return np.concatenate(front), np.concatenate(back), wall, cpu, rss


def compare(ours, theirs):
    ok = np.isfinite(ours) & np.isfinite(theirs)
    o, t = ours[ok], theirs[ok]
    big = np.abs(t) > 1.0
    rel = np.abs(o[big] - t[big]) / np.abs(t[big])
    worst = int(np.argmax(rel)) if rel.size else 0
    return {
        "steps": int(ok.sum()),
        "max_rel": float(rel.max()) if rel.size else float("nan"),
        "at_step": int(np.flatnonzero(ok)[np.flatnonzero(big)[worst]]) if rel.size else -1,
        "theirs_there": float(t[big][worst]) if rel.size else float("nan"),
        "ours_there": float(o[big][worst]) if rel.size else float("nan"),
        "max_abs": float(np.abs(o - t).max()) if o.size else float("nan"),
        "sum_rel": float((o.sum() - t.sum()) / t.sum()) if o.size else float("nan"),
    }


def read_tucson(path):
    df = pd.read_csv(path, index_col=0)
    df.index = pd.DatetimeIndex(df.index).tz_convert("US/Arizona")
    return df


def bench_rows(a, df, n, results):
    mid = n // 2
    year = os.path.join(a.work, "year.csv")
    tenth = os.path.join(a.work, "tenth.csv")
    df.to_csv(year)
    df.iloc[: len(df) // 10].to_csv(tenth)
    if n <= a.full_max:
        picks = np.arange(len(df))
        note = "whole year"
    elif n < a.subset_min:
        picks = np.arange(len(df))
        note = f"whole year, solarfactors in chunks of {a.chunk} steps"
    else:
        picks = np.arange(0, len(df), a.stride)
        note = (f"solarfactors on every {a.stride}th hour ({len(picks)} steps, in chunks of "
                f"{a.chunk}); its year time is extrapolated x{len(df) / len(picks):.1f}")
    for sky in a.skies:
        arrays = {}
        for trunc in [True, False]:
            path = os.path.join(a.work, f"array{n}_{sky}_{'cut' if trunc else 'inf'}.json")
            write_array(path, n, sky, trunc)
            arrays[trunc] = path
        out = os.path.join(a.work, "out.csv")
        p1, w1, c1, r1 = run_penumbra(a.penumbra, arrays[True], year, mid, out)
        sf_front, sf_back, sf_wall, sf_cpu, sf_rss = run_solarfactors(a, n, sky, picks)
        p2, w2, c2, r2 = run_penumbra(a.penumbra, arrays[True], year, mid, out)
        pi, wi, ci, ri = run_penumbra(a.penumbra, arrays[False], year, mid, out)
        _, _, _, r10 = run_penumbra(a.penumbra, arrays[True], tenth, mid, out)
        scale = len(df) / len(picks)
        rec = {
            "rows": n, "sky": sky, "steps": len(df), "solarfactors_steps": len(picks),
            "note": note,
            "penumbra_wall_s": min(w1, w2), "penumbra_cpu_s": min(c1, c2),
            "penumbra_infinite_wall_s": wi, "penumbra_infinite_cpu_s": ci,
            "penumbra_rss_mib": max(r1, r2), "penumbra_rss_tenth_mib": r10,
            "solarfactors_wall_s": sf_wall * scale, "solarfactors_cpu_s": sf_cpu * scale,
            "solarfactors_rss_mib": sf_rss,
        }
        for side, theirs in [("front", sf_front), ("back", sf_back)]:
            col = f"row{mid}_{side}_incident"
            rec[f"{side}_cut"] = compare(p1[col].values[picks], theirs)
            rec[f"{side}_infinite"] = compare(pi[col].values[picks], theirs)
        results.append(rec)
        print(json.dumps(rec), flush=True)


def table(results):
    print(f"{'rows':>4} {'sky':>9} | {'penumbra s':>10} {'cpu':>5} {'MiB':>4} {'1/10y':>5} |"
          f" {'solarfactors s':>14} {'cpu':>7} {'MiB':>5} |"
          f" {'front rel':>9} {'back rel':>9} | {'infinite: front':>15} {'back':>8} {'back sum':>8}")
    for r in results:
        est = "~" if r["solarfactors_steps"] < r["steps"] else " "
        print(f"{r['rows']:>4} {r['sky']:>9} | {r['penumbra_wall_s']:>10.3f}"
              f" {r['penumbra_cpu_s']:>5.2f} {r['penumbra_rss_mib']:>4.0f}"
              f" {r['penumbra_rss_tenth_mib']:>5.0f} |"
              f" {est}{r['solarfactors_wall_s']:>13.1f} {r['solarfactors_cpu_s']:>7.1f}"
              f" {r['solarfactors_rss_mib']:>5.0f} |"
              f" {r['front_cut']['max_rel']:>9.2e} {r['back_cut']['max_rel']:>9.2e} |"
              f" {r['front_infinite']['max_rel']:>15.2e} {r['back_infinite']['max_rel']:>8.2e}"
              f" {r['back_infinite']['sum_rel']:>+8.4f}")
    print("(~: extrapolated from a subset of steps, see the note of that row;"
          " rel: largest hourly |ours - theirs| / theirs over hours with theirs > 1 W/m²;"
          " back sum: relative difference of the year's sums)")


def markdown(results):
    """The table as Markdown, as docs/design.md §13.7 and the README show it."""
    print("| rows | sky | penumbra wall s | CPU s | MiB | solarfactors wall s | CPU s | MiB |"
          " front rel. diff. (±100 m) | back | infinite ground: front | back | back, year |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in results:
        est = "~" if r["solarfactors_steps"] < r["steps"] else ""
        print(f"| {r['rows']} | {r['sky']} | {r['penumbra_wall_s']:.2f} | {r['penumbra_cpu_s']:.2f} |"
              f" {r['penumbra_rss_mib']:.0f} | {est}{r['solarfactors_wall_s']:.0f} |"
              f" {est}{r['solarfactors_cpu_s']:.0f} | {r['solarfactors_rss_mib']:.0f} |"
              f" {r['front_cut']['max_rel']:.1e} | {r['back_cut']['max_rel']:.1e} |"
              f" {r['front_infinite']['max_rel']:.1e} | {r['back_infinite']['max_rel']:.1e} |"
              f" {100 * r['back_infinite']['sum_rel']:+.2f}% |")


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _, _, tucson, n, sky, idx, out = sys.argv
        solarfactors_child(tucson, int(n), sky, np.load(idx), out)
        return
    ap = argparse.ArgumentParser()
    ap.add_argument("--penumbra", required=True)
    ap.add_argument("--tucson", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--full-max", type=int, default=11,
                    help="largest row count for which solarfactors computes the whole year")
    ap.add_argument("--subset-min", type=int, default=31,
                    help="from this row count on, solarfactors computes a subset of the year")
    ap.add_argument("--stride", type=int, default=29,
                    help="from --subset-min rows on, solarfactors computes every STRIDE-th hour")
    ap.add_argument("--chunk", type=int, default=120,
                    help="steps per solarfactors process above --full-max")
    ap.add_argument("--rows", type=int, nargs="+", default=[3, 11, 31])
    ap.add_argument("--skies", nargs="+", default=["isotropic", "perez"],
                    choices=["isotropic", "perez"])
    a = ap.parse_args()
    df = read_tucson(a.tucson)
    results = []
    for n in a.rows:
        bench_rows(a, df, n, results)
    with open(os.path.join(a.work, "b-pv1.json"), "w") as f:
        json.dump(results, f, indent=1)
    table(results)
    markdown(results)


if __name__ == "__main__":
    main()
