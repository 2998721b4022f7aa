"""The `rig estimate` computation done by filterpy 2.0.0, for a side-by-side timing.

    python3 rig-cli/benches/estimate_filterpy.py TRACE.csv OUT.csv

The filter of docs/estimator.md (and of tests/fixtures/kalman_*.csv): paper sigmas, dt = the mean
interval of t_s, x0 = [first dGPS sample, 0, 0, 0, 0], P0 = I; each row predicts, then updates with
the stacked dGPS and accelerometer rows, or with the two accelerometer rows where dgps_dz_m is empty.
Writes the same columns as `rig estimate` (Python's float text, so not byte-identical).
"""

import csv
import sys

import numpy as np
from filterpy.kalman import KalmanFilter

SIGMAS = dict(z=0.0133, zd=8.66e-08, zdd=0.453, mu1=1.473, mu2=0.0146,
              acc1=112.94, acc2=91.105, dgps=0.01)


def main(trace_path, out_path):
    with open(trace_path, newline="") as f:
        rows = [r for r in csv.DictReader(line for line in f if not line.startswith("#"))]
    t = [float(r["t_s"]) for r in rows]
    dt = (t[-1] - t[0]) / (len(t) - 1)
    s = SIGMAS
    kf = KalmanFilter(dim_x=5, dim_z=3)
    kf.F = np.array([[1, dt, 0, 0, 0], [0, 1, dt, 0, 0], [0, 0, 1, 0, 0],
                     [0, 0, 0, 1, 0], [0, 0, 0, 0, 1]], dtype=float)
    kf.Q = np.diag([s["z"] ** 2, s["zd"] ** 2, s["zdd"] ** 2, s["mu1"] ** 2, s["mu2"] ** 2])
    h_all = np.array([[1, 0, 0, 0, 0], [0, 0, 1, 1, 0], [0, 0, 1, 0, 1]], dtype=float)
    r_all = np.diag([s["dgps"] ** 2, s["acc1"] ** 2, s["acc2"] ** 2])
    h_acc, r_acc = h_all[1:], r_all[1:, 1:]
    first = next(float(r["dgps_dz_m"]) for r in rows if r["dgps_dz_m"].strip())
    kf.x = np.array([first, 0.0, 0.0, 0.0, 0.0])
    kf.P = np.eye(5)
    with open(out_path, "w") as out:
        out.write("t_s,est_dz_m,est_dzdot_mps,est_dzddot_mps2,est_mu1_mps2,est_mu2_mps2\n")
        for time, r in zip(t, rows):
            kf.predict()
            acc = [float(r["acc1_mps2"]), float(r["acc2_mps2"])]
            if r["dgps_dz_m"].strip():
                kf.update(np.array([float(r["dgps_dz_m"])] + acc), R=r_all, H=h_all)
            else:
                kf.update(np.array(acc), R=r_acc, H=h_acc)
            out.write(",".join(repr(float(v)) for v in [time, *kf.x]) + "\n")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
