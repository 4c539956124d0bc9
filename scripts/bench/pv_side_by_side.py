"""B-PV1: penumbra pv and solarfactors (pvfactors) on the Tucson tracker year, side by side.

Run by scripts/bench/pv.sh inside its virtual environment. For each row count: the
middle row's hourly front and back incident irradiance from both, with the isotropic
sky (pvfactors' IsotropicOrdered) and the Perez sky (pvlib's pvfactors_timeseries,
HybridPerezOrdered), penumbra with pvfactors' ground cut at ±100 m and with the ground
without end; the largest differences and both tools' wall and CPU times, run
alternately (penumbra, solarfactors, penumbra: the faster penumbra run is kept).
"""
import argparse
import json
import os
import resource
import subprocess
import time

import numpy as np
import pandas as pd


def cpu_children():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_penumbra(exe, array, series, row, out):
    c0, t0 = cpu_children(), time.perf_counter()
    subprocess.run([exe, "pv", array, series, "--rows", str(row), "-o", out],
                   check=True, stderr=subprocess.DEVNULL)
    wall, cpu = time.perf_counter() - t0, cpu_children() - c0
    df = pd.read_csv(out)
    return df, wall, cpu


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


def run_solarfactors(df, n, sky):
    from pvfactors.irradiance import IsotropicOrdered
    from pvfactors.run import run_timeseries_engine
    from pvlib.bifacial.pvfactors import pvfactors_timeseries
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
    return front, back, time.perf_counter() - t0, time.process_time() - p0


def compare(ours, theirs):
    ok = np.isfinite(ours) & np.isfinite(theirs)
    o, t = ours[ok], theirs[ok]
    big = np.abs(t) > 1.0
    rel = np.abs(o[big] - t[big]) / np.abs(t[big])
    worst = int(np.argmax(rel)) if rel.size else 0
    return {
        "steps": int(ok.sum()),
        "max_rel": float(rel.max()) if rel.size else float("nan"),
        "at": float(t[big][worst]) if rel.size else float("nan"),
        "max_abs": float(np.abs(o - t).max()) if o.size else float("nan"),
        "sum_rel": float((o.sum() - t.sum()) / t.sum()) if o.size else float("nan"),
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--penumbra", required=True)
    ap.add_argument("--tucson", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--steps31", type=int, default=300)
    ap.add_argument("--rows", type=int, nargs="+", default=[3, 11, 31])
    a = ap.parse_args()
    df = pd.read_csv(a.tucson, index_col=0)
    df.index = pd.DatetimeIndex(df.index).tz_convert("US/Arizona")
    results = []
    for n in a.rows:
        mid = n // 2
        sub = df
        note = "whole year"
        if n >= 31:
            day = np.flatnonzero(np.isfinite(df.surface_tilt.values))
            pick = day[:: max(1, len(day) // a.steps31)][: a.steps31]
            sub = df.iloc[pick]
            note = f"{len(sub)} daylight steps spread over the year; times extrapolated to 8760"
        series = os.path.join(a.work, f"series{n}.csv")
        sub.to_csv(series)
        for sky in ["isotropic", "perez"]:
            arrays = {}
            for trunc in [True, False]:
                path = os.path.join(a.work, f"array{n}_{sky}_{'cut' if trunc else 'inf'}.json")
                write_array(path, n, sky, trunc)
                arrays[trunc] = path
            out = os.path.join(a.work, "out.csv")
            p1, w1, c1 = run_penumbra(a.penumbra, arrays[True], series, mid, out)
            sf_front, sf_back, sf_wall, sf_cpu = run_solarfactors(sub, n, sky)
            p2, w2, c2 = run_penumbra(a.penumbra, arrays[True], series, mid, out)
            pi, _, _ = run_penumbra(a.penumbra, arrays[False], series, mid, out)
            scale = 8760 / len(sub)
            rec = {
                "rows": n, "sky": sky, "steps": len(sub), "note": note,
                "penumbra_wall_s": min(w1, w2) * scale, "penumbra_cpu_s": min(c1, c2) * scale,
                "solarfactors_wall_s": sf_wall * scale, "solarfactors_cpu_s": sf_cpu * scale,
            }
            for side, theirs in [("front", sf_front), ("back", sf_back)]:
                col = f"row{mid}_{side}_incident"
                rec[f"{side}_cut"] = compare(p1[col].values, theirs)
                rec[f"{side}_infinite"] = compare(pi[col].values, theirs)
            results.append(rec)
            print(json.dumps(rec), flush=True)
    with open(os.path.join(a.work, "b-pv1.json"), "w") as f:
        json.dump(results, f, indent=1)
    print(f"{'rows':>4} {'sky':>9} | {'penumbra s':>10} {'(cpu)':>7} | {'solarfactors s':>14} {'(cpu)':>8} |"
          f" {'front rel':>9} {'back rel':>9} | {'back rel, infinite ground':>25}")
    for r in results:
        print(f"{r['rows']:>4} {r['sky']:>9} | {r['penumbra_wall_s']:>10.3f} {r['penumbra_cpu_s']:>7.2f} |"
              f" {r['solarfactors_wall_s']:>14.2f} {r['solarfactors_cpu_s']:>8.1f} |"
              f" {r['front_cut']['max_rel']:>9.2e} {r['back_cut']['max_rel']:>9.2e} |"
              f" {r['back_infinite']['max_rel']:>25.2e}")


if __name__ == "__main__":
    main()
