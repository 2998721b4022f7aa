#!/usr/bin/env python3
"""MoorDyn-C as the independent peer of `rig tether simulate` (tests/cli_tether_simulate.rs).

    moordyn_tether_peer.py LINE.toml MOTION.csv OUT.csv

Reads the same LINE.toml and MOTION.csv as `rig tether simulate` and writes the same OUT.csv
columns (t_s,tension_top_n,tension_bottom_n,arrival_angle_deg,departure_angle_deg), computed by
MoorDyn-C (PyPI `moordyn`, pinned in requirements.txt) with one line between two coupled points.
Standard library + moordyn only. Written after the documented model of
tests/fixtures/tether_dynamic/moordyn_ref.py (the script that made the fixture's OUT.csv; its
header and the fixture README's numbered points), not copied from it:

* node 0 = MoorDyn end A = bottom, node N = end B = top; the scene is shifted to z - 500 m so
  every node is below MoorDyn's free surface (air as "water", WtrDpth 1e4 m);
* the ends move linearly between rows with the forward-difference velocity (what Step gets) and
  the unstretched length likewise (SetLineUnstretchedLength + ...Vel);
* explicit RK4 at lambda*dtM <= 1 (lambda the fastest segment axial eigenvalue), dtM dividing the
  row interval;
* initial state: the discrete lumped-mass static equilibrium (2x2 Newton for H and V0), injected
  through SaveState/LoadState after Init_NoIC;
* the written tensions are recomputed from the final node positions and velocities as
  EA*max(eps,0) + BA*epsdot of the end segments (MoorDyn's GetLineNodeTen is evaluated at the last
  RK stage), angles are the end segments' chords.
Wrapper trap (moordyn 2.7.x): the setters return None without a reference; re-increment it.
Stderr: MoorDyn's wall time and real-time factor.
"""
import csv
import ctypes
import math
import os
import shutil
import struct
import sys
import tempfile
import time
import tomllib

Z_OFFSET = 500.0
DEPTH = 1.0e4


def incref_none():
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(None))


def read_line(path):
    with open(path, "rb") as f:
        raw = tomllib.load(f)
    line = {"air_density_kg_m3": 1.225, "gravity_mps2": 9.80665}
    line.update(raw)
    if any(v != 0 for v in line.get("wind_mps", [0, 0, 0])):
        raise SystemExit("wind is not supported by this peer")
    area = math.pi / 4 * line["diameter_m"] ** 2
    line["w"] = (line["mass_kg_per_m"] - line["air_density_kg_m3"] * area) * line["gravity_mps2"]
    return line


def read_motion(path):
    names = ["t_s", "bottom_x_m", "bottom_y_m", "bottom_z_m", "top_x_m", "top_y_m", "top_z_m",
             "length_m"]
    with open(path) as f:
        rows = list(csv.DictReader(r for r in f if not r.startswith("#")))
    return [[float(r[n]) for n in names] for r in rows]


def equilibrium(p0, p1, L, N, EA, w):
    """Nodes of the discrete chain at rest: H constant, V_j = V0 + j*w*l, Newton on (H, V0)."""
    dx, dy, dz = (p1[k] - p0[k] for k in range(3))
    dr = math.hypot(dx, dy)
    l, wl = L / N, w * L / N
    chord = math.hypot(dr, dz)
    H = w * L * dr / (8 * math.sqrt(max(L * L - chord * chord, 1e-4 * L * L)))
    V0 = w * L * (dz / max(L, chord) - 1) / 2
    for _ in range(200):
        sx = sz = a = b = c = 0.0
        for j in range(N):
            v = V0 + j * wl
            t = math.hypot(H, v)
            f = l * (1 + t / EA) / t
            sx, sz = sx + H * f, sz + v * f
            k = l / t ** 3
            a, b, c = a + k * v * v + l / EA, b - k * H * v, c + k * H * H + l / EA
        rx, rz = sx - dr, sz - dz
        if math.hypot(rx, rz) < 1e-13 * L:
            break
        det = a * c - b * b
        dH, dV = -(c * rx - b * rz) / det, -(a * rz - b * rx) / det
        s = 1.0
        while H + s * dH <= 0:
            s /= 2
        H, V0 = H + s * dH, V0 + s * dV
    else:
        raise SystemExit("equilibrium did not converge")
    nodes, x, z = [list(p0)], 0.0, 0.0
    for j in range(N):
        v = V0 + j * wl
        t = math.hypot(H, v)
        f = l * (1 + t / EA) / t
        x, z = x + H * f, z + v * f
        nodes.append([p0[0] + dx / dr * x, p0[1] + dy / dr * x, p0[2] + z])
    nodes[N] = list(p1)
    return nodes


def dtm_for(line, N, Lmin, row_dt):
    l = Lmin / N
    EA, m, BA = line["ea_n"], line["mass_kg_per_m"], line["damping_ns"]
    omega = 2 / l * math.sqrt(EA / m)
    zeta = BA / (l * math.sqrt(EA * m))
    lam = omega * (zeta + math.sqrt(zeta * zeta - 1)) if zeta > 1 else omega
    return row_dt / max(1, math.ceil(row_dt * lam - 1e-9))


def input_file(path, line, N, L0, p0, p1, dtm):
    r = repr
    text = f"""--------------------- MoorDyn Input File ------------------------------------
rig tether peer
----------------------- LINE TYPES ------------------------------------------
TypeName Diam Mass/m EA BA/-zeta EI Cd Ca CdAx CaAx
(name) (m) (kg/m) (N) (N-s/-) (N-m^2) (-) (-) (-) (-)
tether {r(float(line['diameter_m']))} {r(float(line['mass_kg_per_m']))} {r(float(line['ea_n']))} {r(float(line['damping_ns']))} 0.0 {r(float(line['cd_normal']))} {r(float(line['ca_normal']))} {r(float(line['cd_axial']))} {r(float(line['ca_axial']))}
---------------------- POINTS --------------------------------
ID Attachment X Y Z Mass Volume CdA Ca
(#) (-) (m) (m) (m) (kg) (m^3) (m^2) (-)
1 Coupled {p0[0]!r} {p0[1]!r} {p0[2]!r} 0 0 0 0
2 Coupled {p1[0]!r} {p1[1]!r} {p1[2]!r} 0 0 0 0
---------------------- LINES --------------------------------------
ID LineType AttachA AttachB UnstrLen NumSegs Outputs
(#) (name) (#) (#) (m) (-) (-)
1 tether 1 2 {L0!r} {N} -
---------------------- OPTIONS -----------------------------------------
{dtm!r} dtM
rk4 tScheme
{float(line['gravity_mps2'])!r} g
{float(line['air_density_kg_m3'])!r} rho
{DEPTH!r} WtrDpth
1 disableOutput
1 disableOutTime
0 writeLog
------------------------- need this line -------------------------------------
"""
    with open(path, "w") as f:
        f.write(text)


def inject(md, moordyn, N, nodes, tmp):
    """State file: b'MoorDyn' + 2 version bytes, then uint64 words: count, n_blocks, and per block
    rows, cols, rows*cols doubles. The line's block is (N-1) x 6 (positions, velocities)."""
    a, b = os.path.join(tmp, "s0.bin"), os.path.join(tmp, "s1.bin")
    moordyn.SaveState(md, a)
    incref_none()
    raw = open(a, "rb").read()
    head, words = raw[:9], list(struct.unpack(f"<{(len(raw) - 9) // 8}Q", raw[9:]))
    p, found = 2, []
    for _ in range(words[1]):
        r, c = words[p], words[p + 1]
        if (r, c) == (N - 1, 6):
            found.append(p + 2)
        p += 2 + r * c
    if head[:7] != b"MoorDyn" or p != len(words) or len(found) != 1:
        raise SystemExit("unexpected MoorDyn state file layout")
    off = found[0]
    for i in range(1, N):
        for k in range(6):
            value = nodes[i][k] if k < 3 else 0.0
            words[off + (i - 1) * 6 + k] = struct.unpack("<Q", struct.pack("<d", value))[0]
    with open(b, "wb") as f:
        f.write(head + struct.pack(f"<{len(words)}Q", *words))
    moordyn.LoadState(md, b)
    incref_none()


def tension(ra, rb, va, vb, l, EA, BA):
    d = [rb[k] - ra[k] for k in range(3)]
    s = math.sqrt(sum(x * x for x in d))
    rate = sum(d[k] * (vb[k] - va[k]) for k in range(3)) / s / l
    return (EA * (s / l - 1) if s > l else 0.0) + BA * rate


def angle(ra, rb):
    return math.degrees(math.atan2(rb[2] - ra[2], math.hypot(rb[0] - ra[0], rb[1] - ra[1])))


def main():
    line_path, motion_path, out_path = sys.argv[1:4]
    line, rows = read_line(line_path), read_motion(motion_path)
    N, EA, BA = int(line["segments"]), line["ea_n"], line["damping_ns"]
    dt = rows[1][0] - rows[0][0]
    shift = lambda r, i: [r[i], r[i + 1], r[i + 2] - Z_OFFSET]
    bot = [shift(r, 1) for r in rows]
    top = [shift(r, 4) for r in rows]
    L = [r[7] for r in rows]
    dtm = dtm_for(line, N, min(L), dt)
    nodes = equilibrium(bot[0], top[0], L[0], N, EA, line["w"])
    t0 = time.perf_counter()
    tmp = tempfile.mkdtemp(prefix="mdpeer_")
    saved = os.dup(1)
    os.dup2(os.open(os.devnull, os.O_WRONLY), 1)  # MoorDyn prints to stdout
    import moordyn

    out = []
    try:
        inp = os.path.join(tmp, "line.txt")
        input_file(inp, line, N, L[0], bot[0], top[0], dtm)
        md = moordyn.Create(inp)
        moordyn.Init_NoIC(md, bot[0] + top[0], [0.0] * 6)
        ln = moordyn.GetLine(md, 1)
        inject(md, moordyn, N, nodes, tmp)
        z = [0.0] * 3
        l0 = L[0] / N
        out.append([rows[0][0], tension(nodes[N - 1], nodes[N], z, z, l0, EA, BA),
                    tension(nodes[0], nodes[1], z, z, l0, EA, BA),
                    angle(nodes[N - 1], nodes[N]), angle(nodes[0], nodes[1])])
        P, V = moordyn.GetLineNodePos, moordyn.GetLineNodeVel
        for k in range(len(rows) - 1):
            vb = [(bot[k + 1][i] - bot[k][i]) / dt for i in range(3)]
            vt = [(top[k + 1][i] - top[k][i]) / dt for i in range(3)]
            moordyn.SetLineUnstretchedLength(ln, L[k])
            incref_none()
            moordyn.SetLineUnstretchedLengthVel(ln, (L[k + 1] - L[k]) / dt)
            incref_none()
            if moordyn.Step(md, bot[k] + top[k], vb + vt, rows[k][0], dt) is None:
                raise SystemExit(f"MoorDyn step failed at t = {rows[k][0]}")
            r = {i: P(ln, i) for i in (0, 1, N - 1, N)}
            v = {i: V(ln, i) for i in (0, 1, N - 1, N)}
            l = moordyn.GetLineUnstretchedLength(ln) / N
            out.append([rows[k + 1][0], tension(r[N - 1], r[N], v[N - 1], v[N], l, EA, BA),
                        tension(r[0], r[1], v[0], v[1], l, EA, BA),
                        angle(r[N - 1], r[N]), angle(r[0], r[1])])
        moordyn.Close(md)
    finally:
        ctypes.CDLL(None).fflush(None)
        os.dup2(saved, 1)
        shutil.rmtree(tmp, ignore_errors=True)
    wall = time.perf_counter() - t0
    with open(out_path, "w") as f:
        f.write("t_s,tension_top_n,tension_bottom_n,arrival_angle_deg,departure_angle_deg\n")
        for row in out:
            f.write(",".join("%.10g" % x for x in row) + "\n")
    sim = rows[-1][0] - rows[0][0]
    print(f"moordyn peer: N={N} dtM={dtm:.6g} s, wall {wall:.2f} s for {sim:.2f} s simulated "
          f"(real-time factor {sim / wall:.2f})", file=sys.stderr)


if __name__ == "__main__":
    main()
