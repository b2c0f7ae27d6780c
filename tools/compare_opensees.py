#!/usr/bin/env python3
"""Side by side: the same free-free rod in dthsim and in OpenSeesPy, on the same machine.

Model (both codes): the paper's 89 mm steel string (Table 1: S = 0.0057 m^2, rho = 7850 kg/m^3,
E = 2.06e11 Pa), length L, N two-node bar elements, consistent mass, Rayleigh damping
C = alpha M + beta K, Newmark average acceleration (beta = 1/4, gamma = 1/2), both ends free,
start from rest, and the paper's pulse (Eq. 22, positive part, T = 0.05 s) on the bottom node.
The force is sampled at the step times t_k = k dt once, here, and given to both codes as the
same table (dthsim: a `kind = "csv"` excitation; OpenSees: a `Path` time series), both of which
interpolate linearly, so both see exactly F(t_k) at every step.

Both codes solve the same linear equations
    (M + dt/2 C + dt^2/4 K) a_{k+1} = F_{k+1} b - C v* - K u*
so the results must agree to solver precision. Compared: the stress and the displacement
relative to the rigid-body motion at two probes (x = 0.3 L inside an element, and the bottom
end), as max |dthsim - OpenSees| / max |OpenSees| over all steps.

Timing: the OpenSees analysis loop alone (`ops.analyze(steps, dt)`, no recorders) and dthsim's
time loop alone (the `ns per DOF-step` of the loop that `dthsim run` prints, with samples every 1000 steps), per
DOF-step. The results come from second runs that record every step.

Whole job (`--job whole`, the default; issue 16): 60 m, 1 s (20 blows), probes at 10 kHz, and
each code's wall time for the whole job: dthsim from process start to the MCAP file closed
(setup, time loop, every output channel it writes by default), OpenSees from the model build
to the probe CSV written (the Python loop of `analyze(every, dt)` and `nodeDisp` per sample).
Agreement: stress at the two probes and absolute displacement (dthsim: relative + rigid-body
`/rigid`), as max |dthsim - OpenSees| / max |OpenSees| over the common samples.

Usage: python3 tools/compare_opensees.py [--job whole|loop] [--dthsim target/release/dthsim]
       [--elements 1000] [--length 60] [--duration 1] [--rate 10000] [--steps 2000]
       [--tol 1e-6] [--repeat 3]
Needs: pip install openseespy mcap (and Debian's libblas3 liblapack3); without them it says so
and exits 2. Exit status 1 if the results differ by more than --tol.
"""

import argparse
import json
import math
import os
import platform
import re
import subprocess
import sys
import tempfile
import time

# Paper Table 1 and Eq. 22.
AREA_M2 = 0.0057
DENSITY_KG_M3 = 7850.0
YOUNGS_PA = 2.06e11
QUARTIC = [-22086.49, 1.35e10, -9.08e13, 2.13e17, -1.81e20]  # ascending powers of t (N, s)
TAU_S = 3.5e-4
PERIOD_S = 0.05
# Rayleigh: zeta = 0.001 at 20 Hz and about 0.001 at 2 kHz.
ALPHA_PER_S = 0.2488
BETA_S = 1.576e-7


def pulse(t):
    """Paper pulse, positive part, periodic."""
    s = math.fmod(t, PERIOD_S)
    if s < 0.0 or s >= TAU_S:
        return 0.0
    f = 0.0
    for c in reversed(QUARTIC):
        f = f * s + c
    return max(f, 0.0)


def run_opensees(n_el, length, dt, forces, record):
    """Builds and runs the OpenSees model. Returns (loop seconds, per-step node displacements
    of the requested nodes or None)."""
    import openseespy.opensees as ops

    h = length / n_el
    ops.wipe()
    ops.model("basic", "-ndm", 1, "-ndf", 1)
    for i in range(n_el + 1):
        ops.node(i + 1, i * h)
    ops.uniaxialMaterial("Elastic", 1, YOUNGS_PA)
    for e in range(n_el):
        ops.element("Truss", e + 1, e + 1, e + 2, AREA_M2, 1,
                    "-rho", DENSITY_KG_M3 * AREA_M2, "-cMass", 1, "-doRayleigh", 1)
    times = [k * dt for k in range(len(forces))]
    ops.timeSeries("Path", 1, "-time", *times, "-values", *forces)
    ops.pattern("Plain", 1, 1)
    ops.load(n_el + 1, 1.0)
    ops.rayleigh(ALPHA_PER_S, BETA_S, 0.0, 0.0)
    ops.constraints("Plain")
    ops.numberer("RCM")
    ops.system("BandSPD")
    ops.test("NormDispIncr", 1e-12, 10)
    ops.algorithm("Linear")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    steps = len(forces) - 1
    if record is None:
        t0 = time.perf_counter()
        status = ops.analyze(steps, dt)
        elapsed = time.perf_counter() - t0
        if status != 0:
            raise RuntimeError(f"OpenSees analyze returned {status}")
        ops.wipe()
        return elapsed, None
    out = [[0.0] * len(record)]
    for _ in range(steps):
        if ops.analyze(1, dt) != 0:
            raise RuntimeError("OpenSees analyze failed")
        out.append([ops.nodeDisp(i + 1, 1) for i in record])
    ops.wipe()
    return None, out


def write_scenario(folder, n_el, length, dt, steps, probes, sample_rate_hz):
    csv = os.path.join(folder, "force.csv")
    with open(csv, "w") as f:
        f.write("t_s,force_n\n")
        for k in range(steps + 1):
            f.write(f"{k * dt!r},{pulse(k * dt)!r}\n")
    toml = os.path.join(folder, "rod.toml")
    probe_text = "".join(
        f'\n[[output.probes]]\nname = "p{i}"\ndepth_m = {x!r}\n' for i, x in enumerate(probes)
    )
    with open(toml, "w") as f:
        f.write(f"""name = "opensees-side-by-side"
[[string.sections]]
length_m = {length!r}
area_m2 = {AREA_M2!r}
density_kg_m3 = {DENSITY_KG_M3!r}
youngs_modulus_pa = {YOUNGS_PA!r}

[mesh]
elements = {n_el}
mass = "consistent"

[top]
kind = "free"

[damping]
kind = "rayleigh"
alpha_per_s = {ALPHA_PER_S!r}
beta_s = {BETA_S!r}

[excitation]
kind = "csv"
path = "force.csv"

[integration]
method = "average_acceleration"
dt_s = {dt!r}
duration_s = {steps * dt!r}

[output]
sample_rate_hz = {sample_rate_hz!r}
{probe_text}""")
    return toml


def run_dthsim(exe, toml, out):
    p = subprocess.run([exe, "run", toml, "-o", out], capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"dthsim run failed:\n{p.stdout}\n{p.stderr}")
    m = re.search(r"loop ([0-9.]+) s\), ([0-9.]+) ns per DOF-step", p.stdout + p.stderr)
    steps = re.search(r"steps (\d+) x (\d+) DOF", p.stdout + p.stderr)
    if not (m and steps):
        raise RuntimeError(f"no timing in dthsim output:\n{p.stdout}\n{p.stderr}")
    # The loop time is printed to 0.01 s; the per-DOF-step figure to 0.01 ns.
    return float(m.group(2)), int(steps.group(1)), int(steps.group(2)), p.stdout


def read_probes(path):
    from mcap.reader import make_reader

    rows = []
    with open(path, "rb") as f:
        for _, _, msg in make_reader(f).iter_messages(topics=["/probes"]):
            rows.append(json.loads(msg.data))
    rows.sort(key=lambda r: r["t_s"])
    return rows


def need_modules():
    """Exits 2 with how to install them when openseespy or mcap cannot be imported."""
    missing = []
    for name, pkg in (("openseespy.opensees", "openseespy"), ("mcap.reader", "mcap")):
        try:
            __import__(name)
        except Exception as e:  # ImportError, or openseespy's RuntimeError without its libraries
            missing.append((pkg, f"{type(e).__name__}: {e}"))
    if missing:
        for pkg, why in missing:
            print(f"compare_opensees: cannot import {pkg} ({why})", file=sys.stderr)
        print("install with: pip install openseespy mcap   (openseespy also needs Debian's "
              "libblas3 liblapack3: apt-get install libblas3 liblapack3)", file=sys.stderr)
        sys.exit(2)


def opensees_whole_job(n_el, length, dt, forces, every, nodes, out_csv):
    """The whole job in OpenSees: build the model, run every step, record the displacement of
    `nodes` every `every` steps, write them to `out_csv`. Returns (wall seconds, samples)."""
    t0 = time.perf_counter()
    import openseespy.opensees as ops

    h = length / n_el
    ops.wipe()
    ops.model("basic", "-ndm", 1, "-ndf", 1)
    for i in range(n_el + 1):
        ops.node(i + 1, i * h)
    ops.uniaxialMaterial("Elastic", 1, YOUNGS_PA)
    for e in range(n_el):
        ops.element("Truss", e + 1, e + 1, e + 2, AREA_M2, 1,
                    "-rho", DENSITY_KG_M3 * AREA_M2, "-cMass", 1, "-doRayleigh", 1)
    times = [k * dt for k in range(len(forces))]
    ops.timeSeries("Path", 1, "-time", *times, "-values", *forces)
    ops.pattern("Plain", 1, 1)
    ops.load(n_el + 1, 1.0)
    ops.rayleigh(ALPHA_PER_S, BETA_S, 0.0, 0.0)
    ops.constraints("Plain")
    ops.numberer("RCM")
    ops.system("BandSPD")
    ops.test("NormDispIncr", 1e-12, 10)
    ops.algorithm("Linear")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    steps = len(forces) - 1
    out = [[0.0] * len(nodes)]
    done = 0
    while done < steps:
        k = min(every, steps - done)
        if ops.analyze(k, dt) != 0:
            raise RuntimeError("OpenSees analyze failed")
        done += k
        out.append([ops.nodeDisp(i + 1, 1) for i in nodes])
    ops.wipe()
    with open(out_csv, "w") as f:
        for k, row in enumerate(out):
            f.write(f"{min(k * every, steps) * dt!r}," + ",".join(repr(v) for v in row) + "\n")
    return time.perf_counter() - t0, out


def read_rigid(path):
    from mcap.reader import make_reader

    rows = []
    with open(path, "rb") as f:
        for _, _, msg in make_reader(f).iter_messages(topics=["/rigid"]):
            rows.append(json.loads(msg.data))
    rows.sort(key=lambda r: r["t_s"])
    return rows


def whole_job(args):
    """The whole job: 60 m, 1 s (20 blows), probes at 10 kHz, both codes' wall time including
    setup and output; medians of --repeat runs of each."""
    n_el, length = args.elements, args.length
    h = length / n_el
    a = math.sqrt(YOUNGS_PA / DENSITY_KG_M3)
    dt = h / a / math.sqrt(2.0)
    steps = int(round(args.duration / dt))
    every = max(1, int(round(1.0 / (args.rate * dt))))
    forces = [pulse(k * dt) for k in range(steps + 1)]
    e0 = int(0.3 * n_el)
    probes = [(e0 + 0.5) * h, length]
    nodes = [e0, e0 + 1, n_el - 1, n_el]
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.2f}")
    print(f"whole job: L = {length} m, {n_el} elements ({n_el + 1} DOF), consistent mass, "
          f"Rayleigh, dt = {dt:.6e} s, {steps} steps = {steps * dt:.4f} s "
          f"({steps * dt / PERIOD_S:.0f} blows), probes every {every} steps "
          f"({1.0 / (every * dt):.1f} Hz)")
    with tempfile.TemporaryDirectory() as tmp:
        toml = write_scenario(tmp, n_el, length, dt, steps, probes, 1.0 / (every * dt))
        out = os.path.join(tmp, "job.mcap")
        t_dt = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            _, st_steps, st_dofs, text = run_dthsim(args.dthsim, toml, out)
            t_dt.append(time.perf_counter() - t0)
        if st_steps != steps or st_dofs != n_el + 1:
            raise RuntimeError(f"dthsim ran {st_steps} x {st_dofs}, expected {steps} x {n_el + 1}")
        form = re.search(r"DOF \(([a-z ()]+) formulation\)", text)
        rows, rigid = read_probes(out), read_rigid(out)
        t_os = []
        for _ in range(args.repeat):
            t, disp = opensees_whole_job(n_el, length, dt, forces, every, nodes,
                                         os.path.join(tmp, "os.csv"))
            t_os.append(t)
    t_dt, t_os = sorted(t_dt)[len(t_dt) // 2], sorted(t_os)[len(t_os) // 2]
    print(f"dthsim whole job ({form.group(1) if form else '?'} formulation): {t_dt:.3f} s wall "
          f"(median of {args.repeat}, process start to MCAP closed)")
    print(f"OpenSees whole job: {t_os:.3f} s wall (median of {args.repeat}, model build to CSV written)")
    print(f"speed ratio OpenSees / dthsim (whole job): {t_os / t_dt:.1f} (target >= 300)")
    # dthsim writes at its samples (every `every` steps and the last step); compare where
    # both have a sample at the same step.
    rig = {round(g["t_s"] / dt): g["displacement_m"] for g in rigid}
    by_t = {round(r["t_s"] / dt): (r, rig[round(r["t_s"] / dt)]) for r in rows}
    worst = {}
    for k, u in enumerate(disp):
        step = min(k * every, steps)
        if step not in by_t:
            raise RuntimeError(f"dthsim has no sample at step {step}")
        row, big_u = by_t[step]
        os_vals = {
            "stress_0.3L": YOUNGS_PA * (u[1] - u[0]) / h,
            "stress_bottom": YOUNGS_PA * (u[3] - u[2]) / h,
            "u_0.3L": 0.5 * (u[0] + u[1]),
            "u_bottom": u[3],
        }
        dt_vals = {
            "stress_0.3L": row["stress_pa"][0],
            "stress_bottom": row["stress_pa"][1],
            "u_0.3L": row["u_rel_m"][0] + big_u,
            "u_bottom": row["u_rel_m"][1] + big_u,
        }
        for key, ref in os_vals.items():
            d, s = worst.get(key, (0.0, 0.0))
            worst[key] = (max(d, abs(dt_vals[key] - ref)), max(s, abs(ref)))
    ok = True
    for key, (d, s) in worst.items():
        rel = d / s if s > 0 else float("inf")
        ok &= rel <= args.tol
        print(f"{key:14s} max |dthsim - OpenSees| = {d:.3e} of peak {s:.4e}: relative {rel:.2e}")
    print(f"agreement within {args.tol:g}: {'yes' if ok else 'NO'}")
    return 0 if ok else 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dthsim", default="target/release/dthsim")
    ap.add_argument("--elements", type=int, default=1000)
    ap.add_argument("--length", type=float, default=60.0, help="string length, m")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--tol", type=float, default=1e-6)
    ap.add_argument("--repeat", type=int, default=3, help="timing runs of each code (median)")
    ap.add_argument("--job", choices=["whole", "loop"], default="whole",
                    help="whole: the whole job (setup, every step, output) of --duration s with "
                    "probes at --rate Hz; loop: the step loops alone over --steps steps")
    ap.add_argument("--duration", type=float, default=1.0, help="whole job: simulated s")
    ap.add_argument("--rate", type=float, default=10_000.0, help="whole job: probe rate, Hz")
    args = ap.parse_args()
    need_modules()
    if args.job == "whole":
        return whole_job(args)

    n_el, length, steps = args.elements, args.length, args.steps
    h = length / n_el
    a = math.sqrt(YOUNGS_PA / DENSITY_KG_M3)
    dt = h / a / math.sqrt(2.0)  # Courant 1/sqrt(2)
    dofs = n_el + 1
    forces = [pulse(k * dt) for k in range(steps + 1)]
    # Probe 0: x = 0.3 L moved to the middle of its element (stress is per element); probe 1:
    # the bottom end.
    e0 = int(0.3 * n_el)
    probes = [(e0 + 0.5) * h, length]
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.2f}")
    print(f"model: L = {length} m, {n_el} elements ({dofs} DOF), consistent mass, Rayleigh "
          f"alpha = {ALPHA_PER_S} 1/s, beta = {BETA_S} s, dt = {dt:.6e} s, {steps} steps")

    # Timing.
    t_os = sorted(run_opensees(n_el, length, dt, forces, None)[0] for _ in range(args.repeat))
    t_os = t_os[len(t_os) // 2]
    with tempfile.TemporaryDirectory() as tmp:
        toml = write_scenario(tmp, n_el, length, dt, steps, probes, 1.0 / (1000 * dt))
        runs = [run_dthsim(args.dthsim, toml, os.path.join(tmp, "t.mcap")) for _ in range(args.repeat)]
        runs.sort(key=lambda r: r[0])
        ns_dt, st_steps, st_dofs, _ = runs[len(runs) // 2]
        if st_steps != steps or st_dofs != dofs:
            raise RuntimeError(f"dthsim ran {st_steps} x {st_dofs}, expected {steps} x {dofs}")
        # Results at every step.
        toml = write_scenario(tmp, n_el, length, dt, steps, probes, 1.0 / dt)
        out = os.path.join(tmp, "r.mcap")
        run_dthsim(args.dthsim, toml, out)
        rows = read_probes(out)
    ns_os = t_os * 1e9 / (steps * dofs)
    t_dt = ns_dt * steps * dofs * 1e-9
    print(f"OpenSees analysis loop: {t_os:.4f} s = {ns_os:.1f} ns per DOF-step (median of {args.repeat})")
    print(f"dthsim time loop:       {t_dt:.4f} s = {ns_dt:.2f} ns per DOF-step (median of {args.repeat})")
    print(f"speed ratio OpenSees / dthsim: {t_os / t_dt:.1f}")

    # OpenSees results at every node (rigid motion needs them all).
    _, disp = run_opensees(n_el, length, dt, forces, list(range(dofs)))
    if len(rows) != steps + 1:
        raise RuntimeError(f"dthsim wrote {len(rows)} samples, expected {steps + 1}")
    # Rigid displacement U = w.u / m with w = M 1 (consistent mass: rho S h, halved at the ends).
    w = [DENSITY_KG_M3 * AREA_M2 * h] * dofs
    w[0] *= 0.5
    w[-1] *= 0.5
    mass = DENSITY_KG_M3 * AREA_M2 * length
    worst = {}
    for k, (row, u) in enumerate(zip(rows, disp)):
        if abs(row["t_s"] - k * dt) > 1e-9 * dt * (k + 1):
            raise RuntimeError(f"sample {k} at t = {row['t_s']}, expected {k * dt}")
        rigid = sum(wi * ui for wi, ui in zip(w, u)) / mass
        os_vals = {
            "stress_0.3L": YOUNGS_PA * (u[e0 + 1] - u[e0]) / h,
            "stress_bottom": YOUNGS_PA * (u[n_el] - u[n_el - 1]) / h,
            "u_rel_0.3L": 0.5 * (u[e0] + u[e0 + 1]) - rigid,
            "u_rel_bottom": u[n_el] - rigid,
        }
        dt_vals = {
            "stress_0.3L": row["stress_pa"][0],
            "stress_bottom": row["stress_pa"][1],
            "u_rel_0.3L": row["u_rel_m"][0],
            "u_rel_bottom": row["u_rel_m"][1],
        }
        for key, ref in os_vals.items():
            d, s = worst.get(key, (0.0, 0.0))
            worst[key] = (max(d, abs(dt_vals[key] - ref)), max(s, abs(ref)))
    ok = True
    for key, (d, s) in worst.items():
        rel = d / s if s > 0 else float("inf")
        ok &= rel <= args.tol
        print(f"{key:14s} max |dthsim - OpenSees| = {d:.3e} of peak {s:.4e}: relative {rel:.2e}")
    print(f"agreement within {args.tol:g}: {'yes' if ok else 'NO'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
