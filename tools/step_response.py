#!/usr/bin/env python3
"""Independent check of the article's position-loop step response with python-control and scipy.

Builds eq. 24/25 from plant-sim/params/article.toml (z jack), closes the rate loop of Fig. 5
(Va = Ka*(u - Kr*wm)), discretizes it with a zero-order hold at T = 0.02 s, closes the
proportional position loop of Fig. 6 (u = Kp*Ng*Nj*(r - xo), no delay, unity feedback) and
computes the step response to r = 0.0001 m on 0..4 s. Runs `srp step --size 0.0001 --csv` and
compares the two series sample by sample, and times both computations.

    python3 -m venv tools/.venv && tools/.venv/bin/pip install -r tools/requirements.txt
    cargo build --release -p srp
    tools/.venv/bin/python tools/step_response.py [--srp target/release/srp] [--size 0.0001]
"""

import argparse
import math
import pathlib
import subprocess
import sys
import time
import tomllib

import numpy as np
import scipy.signal
import control as ct

ROOT = pathlib.Path(__file__).resolve().parent.parent


def article_matrices(p, jacks=3):
    m, d, pos = p["motor"], p["drivetrain"], p["positioner"]
    je = m["inertia_kg_m2"] + d["gearbox_inertia_kg_m2"]
    kg, kc = d["gearbox_stiffness_n_m_per_rad"], d["coupling_stiffness_n_m_per_rad"]
    ke = kg * kc / (kg + kc)
    ng = d["gear_ratio"]
    nj = 2 * math.pi * d["jackscrew_rev_per_m"]
    jc, jj, kj = d["coupling_inertia_kg_m2"], d["jackscrew_inertia_kg_m2"], d["jackscrew_stiffness_n_m_per_rad"]
    ms = (pos["subreflector_mass_kg"] + pos["torus_mass_kg"]) / jacks + pos["jack_assembly_mass_kg"]
    meff = nj**2 * jj + ms
    dm, kt, kb = m["viscous_damping_n_m_s_per_rad"], m["torque_constant_n_m_per_a"], m["back_emf_v_s_per_rad"]
    ra, la = m["resistance_ohm"], m["inductance_h"]
    a = np.zeros((7, 7))
    a[0, 1] = 1
    a[1, :] = [-ke / (ng**2 * je), -dm / je, ke / (ng * je), 0, 0, 0, kt / je]
    a[2, 3] = 1
    a[3, :] = [ke / (ng * jc), 0, -(ke + kj) / jc, 0, nj * kj / jc, 0, 0]
    a[4, 5] = 1
    a[5, :] = [0, 0, nj * kj / meff, 0, -(nj**2) * kj / meff, 0, 0]
    a[6, :] = [0, -kb / la, 0, 0, 0, 0, -ra / la]
    b = np.zeros((7, 1))
    b[6, 0] = 1 / la
    return a, b, ng * nj


def closed_rate_loop(p, a, b):
    amp = p["amplifier"]
    ka = amp["gain_v_per_v"]
    kr = amp["resolver_volts_v"] / (amp["resolver_speed_rpm"] * 2 * math.pi / 60)
    acl = a.copy()
    acl[6, 1] -= ka * kr / p["motor"]["inductance_h"]
    return acl, b * ka


def python_control_step(p, size_m, t_end):
    """python-control: ss -> c2d(zoh) -> feedback -> step_response. Returns (t, x)."""
    a, b, rad_per_m = article_matrices(p)
    acl, bcl = closed_rate_loop(p, a, b)
    c = np.zeros((1, 7))
    c[0, 4] = 1
    t_s = p["loops"]["position_sample_s"]
    kp = p["loops"]["position_gain_per_s"]
    g = ct.ss(acl, bcl, c, np.zeros((1, 1)))
    gd = ct.c2d(g, t_s, method="zoh")
    loop = ct.feedback(kp * rad_per_m * gd, 1)
    t = np.arange(0, t_end + t_s / 2, t_s)
    resp = ct.step_response(loop, T=t)
    return resp.time, size_m * np.squeeze(resp.outputs)


def scipy_step(p, size_m, t_end):
    """scipy: cont2discrete(zoh) then the closed loop x+ = (Phi - Gamma K C) x + Gamma K r."""
    a, b, rad_per_m = article_matrices(p)
    acl, bcl = closed_rate_loop(p, a, b)
    c = np.zeros((1, 7))
    c[0, 4] = 1
    t_s = p["loops"]["position_sample_s"]
    k = p["loops"]["position_gain_per_s"] * rad_per_m
    phi, gam, _, _, _ = scipy.signal.cont2discrete((acl, bcl, c, np.zeros((1, 1))), t_s, method="zoh")
    n = int(round(t_end / t_s)) + 1
    sys_cl = scipy.signal.dlti(phi - gam @ (k * c), gam * k, c, np.zeros((1, 1)), dt=t_s)
    t, y = scipy.signal.dstep(sys_cl, n=n)
    return t, size_m * np.squeeze(y[0])


def timed(fn, *args, repeat=20):
    fn(*args)
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn(*args)
        best = min(best, time.perf_counter() - t0)
    return out, best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--srp", default=str(ROOT / "target" / "release" / "srp"))
    ap.add_argument("--size", type=float, default=0.0001)
    ap.add_argument("--params", default=str(ROOT / "plant-sim" / "params" / "article.toml"))
    args = ap.parse_args()
    p = tomllib.loads(pathlib.Path(args.params).read_text())
    t_end = 4.0

    (t_pc, x_pc), dt_pc = timed(python_control_step, p, args.size, t_end)
    (t_sp, x_sp), dt_sp = timed(scipy_step, p, args.size, t_end)

    cmd = [args.srp, "step", "--size", str(args.size), "--csv", "--time", "200", "--params", args.params]
    run = subprocess.run(cmd, capture_output=True, text=True, check=True)
    rows = [line.split(",") for line in run.stdout.strip().splitlines()[1:]]
    t_rs = np.array([float(r[0]) for r in rows])
    x_rs = np.array([float(r[1]) for r in rows])
    rust_s = None
    for line in run.stderr.splitlines():
        if line.startswith("computed in"):
            rust_s = float(line.split()[2]) * 1e-6

    n = min(len(x_pc), len(x_rs), len(x_sp))
    if not (np.allclose(t_pc[:n], t_rs[:n]) and np.allclose(t_sp[:n], t_rs[:n])):
        sys.exit("time grids differ")
    d_pc = np.max(np.abs(x_pc[:n] - x_rs[:n]))
    d_sp = np.max(np.abs(x_sp[:n] - x_rs[:n]))
    print(f"samples compared            {n} (0..{t_end} s every {p['loops']['position_sample_s']} s), step {args.size} m")
    print(f"max |python-control - srp|  {d_pc:.3e} m  ({d_pc / args.size:.2e} of the step)")
    print(f"max |scipy - srp|           {d_sp:.3e} m  ({d_sp / args.size:.2e} of the step)")
    print(f"python-control time         {dt_pc * 1e3:.3f} ms (best of 20: c2d + feedback + step_response)")
    print(f"scipy time                  {dt_sp * 1e3:.3f} ms (best of 20: cont2discrete + dstep)")
    if rust_s is not None:
        print(f"srp time                    {rust_s * 1e6:.1f} us (mean of 200: discretize + simulate)")
        print(f"ratio python-control / srp  {dt_pc / rust_s:.0f}x")
        print(f"ratio scipy / srp           {dt_sp / rust_s:.0f}x")
    print(f"versions                    numpy {np.__version__}, scipy {scipy.__version__}, control {ct.__version__}")


if __name__ == "__main__":
    main()
