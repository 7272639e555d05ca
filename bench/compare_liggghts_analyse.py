#!/usr/bin/env python3
"""Analysis step of bench/compare_liggghts.sh (run in bench/work/<bed>/).

Reads times.txt ("code workers loop_s" per run), the start dump and the final
dumps of both codes; writes bench/results/compare_liggghts_<bed>.json and
prints the table and the physics check (kinetic energy and bed height of
both codes after the run).
"""
import datetime
import json
import math
import os
import platform

RHO = 1053.0  # kg/m3, ../shared/bench/liggghts/bench.in


def read_dump(path):
    with open(path) as f:
        lines = f.read().splitlines()
    n = int(lines[lines.index("ITEM: NUMBER OF ATOMS") + 1])
    h = next(i for i, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
    cols = lines[h].split()[2:]
    atoms = {}
    for l in lines[h + 1:h + 1 + n]:
        v = dict(zip(cols, map(float, l.split())))
        atoms[int(v["id"])] = v
    return atoms


def physics(atoms):
    ke_t = ke_r = 0.0
    tops = []
    for a in atoms.values():
        r = a["radius"]
        m = RHO * 4.0 / 3.0 * math.pi * r ** 3
        ke_t += 0.5 * m * (a["vx"] ** 2 + a["vy"] ** 2 + a["vz"] ** 2)
        ke_r += 0.5 * 0.4 * m * r * r * (a["omegax"] ** 2 + a["omegay"] ** 2 + a["omegaz"] ** 2)
        tops.append(a["z"] + r)
    tops.sort()
    return {"ke_translational_j": ke_t, "ke_rotational_j": ke_r,
            "bed_top_p99_m": tops[int(0.99 * (len(tops) - 1))], "bed_top_max_m": tops[-1],
            "mean_z_m": sum(a["z"] for a in atoms.values()) / len(atoms)}


def displacement(a, b):
    d2 = [(a[i]["x"] - b[i]["x"]) ** 2 + (a[i]["y"] - b[i]["y"]) ** 2 + (a[i]["z"] - b[i]["z"]) ** 2 for i in a]
    return math.sqrt(sum(d2) / len(d2)), math.sqrt(max(d2))


def main():
    bed = os.environ["BED"]
    steps = int(os.environ["STEPS"])
    times = {}
    for line in open("times.txt"):
        code, workers, t = line.split()
        times.setdefault((code, int(workers)), []).append(float(t))
    start = read_dump("start.dump")
    n = len(start)
    rows = []
    for w in (1, 2):
        lt, dt = min(times[("liggghts", w)]), min(times[("demcal", w)])
        rows.append({"workers": w,
                     "liggghts_loop_s": lt, "liggghts_ms_per_step": 1e3 * lt / steps,
                     "liggghts_ns_per_particle_step": 1e9 * lt / (steps * n),
                     "demcal_loop_s": dt, "demcal_ms_per_step": 1e3 * dt / steps,
                     "demcal_ns_per_particle_step": 1e9 * dt / (steps * n),
                     "speedup_liggghts_over_demcal": lt / dt,
                     "liggghts_all_s": times[("liggghts", w)], "demcal_all_s": times[("demcal", w)]})
        if ("base", w) in times:
            bt = min(times[("base", w)])
            rows[-1].update({"base_demcal_loop_s": bt, "base_demcal_ms_per_step": 1e3 * bt / steps,
                             "speedup_liggghts_over_base_demcal": lt / bt, "base_all_s": times[("base", w)]})
    phys = {"start": physics(start)}
    finals = {}
    for name, path in (("liggghts_np1", "liggghts_final_np1.dump"), ("liggghts_np2", "liggghts_final_np2.dump"),
                       ("demcal_t1", "demcal_final_t1.dump"), ("demcal_t2", "demcal_final_t2.dump")):
        finals[name] = read_dump(path)
        phys[name] = physics(finals[name])
    rms, mx = displacement(finals["liggghts_np1"], finals["demcal_t1"])
    phys["demcal_t1_vs_liggghts_np1_displacement_rms_m"] = rms
    phys["demcal_t1_vs_liggghts_np1_displacement_max_m"] = mx
    d = 2.0 * next(iter(start.values()))["radius"]
    dh = abs(phys["demcal_t1"]["bed_top_p99_m"] - phys["liggghts_np1"]["bed_top_p99_m"])
    phys["bed_height_difference_m"] = dh
    phys["bed_height_within_one_diameter"] = dh < d
    dj = json.load(open("demcal_t1.json"))
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    out = {"benchmark": f"{bed} bed, ../shared/bench/liggghts/bench.in model",
           "date": datetime.datetime.now().isoformat(timespec="seconds"), "demcal_commit": os.environ.get("GIT_REV"),
           "machine": {"nproc": os.cpu_count(), "cpu": cpu, "kernel": platform.release(),
                       "uptime_before": os.environ["UPTIME_BEFORE"], "uptime_after": os.environ["UPTIME_AFTER"]},
           "particles": n, "steps": steps, "repetitions": int(os.environ["REPS"]), "time_step_s": 5e-6,
           "timing": "best of the repetitions; LIGGGHTS 'Loop time', demcal steady_clock around Run(steps)",
           "demcal_model": {k: dj.get(k) for k in ("k_n_pp_n_m", "k_n_pw_n_m", "list_pairs", "neighbor_builds",
                                                   "percent_of_rayleigh", "steps_per_collision",
                                                   "history_pairs_read", "history_pairs_matched",
                                                   "history_walls_read", "history_walls_matched")},
           "results": rows, "physics": phys}
    with open(os.path.join(os.environ["RESULTS"], f"compare_liggghts_{bed}.json"), "w") as f:
        json.dump(out, f, indent=1)

    print()
    print(f"{bed} bed, {n} spheres, {steps} steps, best of {out['repetitions']}; contact history carried: "
          f"{dj.get('history_pairs_matched')} of {dj.get('history_pairs_read')} pair springs, "
          f"{dj.get('history_walls_matched')} of {dj.get('history_walls_read')} wall springs")
    print(f"{'workers':>7} | {'LIGGGHTS ms/step':>16} {'ns/p-step':>9} | {'demcal ms/step':>14} {'ns/p-step':>9} | "
          f"{'LIGGGHTS/demcal':>15}")
    for r in rows:
        base = (f"   (earlier demcal build: {r['base_demcal_ms_per_step']:.3f} ms/step, "
                f"LIGGGHTS/it {r['speedup_liggghts_over_base_demcal']:.2f})") if "base_demcal_ms_per_step" in r else ""
        print(f"{r['workers']:>7} | {r['liggghts_ms_per_step']:>16.3f} {r['liggghts_ns_per_particle_step']:>9.1f} | "
              f"{r['demcal_ms_per_step']:>14.3f} {r['demcal_ns_per_particle_step']:>9.1f} | "
              f"{r['speedup_liggghts_over_demcal']:>15.2f}{base}")
    print()
    print(f"{'state':>13} | {'KE trans (J)':>12} {'KE rot (J)':>11} | {'top p99 (m)':>11} {'top max (m)':>11}")
    for k in ("start", "liggghts_np1", "liggghts_np2", "demcal_t1", "demcal_t2"):
        p = phys[k]
        print(f"{k:>13} | {p['ke_translational_j']:>12.3e} {p['ke_rotational_j']:>11.3e} | "
              f"{p['bed_top_p99_m']:>11.5f} {p['bed_top_max_m']:>11.5f}")
    print(f"bed height (p99 of z+r) demcal - LIGGGHTS: {dh:.2e} m (d = {d:.2e} m): {'OK' if dh < d else 'MISMATCH'}; "
          f"positions after {steps} steps: rms {rms:.2e} m, max {mx:.2e} m")


if __name__ == "__main__":
    main()
