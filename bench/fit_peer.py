"""numpy / scikit-learn peer of bench_fit: the same quadratic design (N x 136) and targets
(N x 48), written by bench_fit as raw little-endian float64 in column-major order, solved with
numpy.linalg.lstsq (rcond=None) and sklearn.linear_model.LinearRegression(fit_intercept=False)
(the design has its own intercept column; the same least-squares problem). Prints one line per
method: name, then the process CPU seconds of each repetition; and writes numpy's solution (F x 48, same
raw layout) next to the inputs for bench_fit's accuracy check."""
import sys
import time

import numpy as np
from sklearn.linear_model import LinearRegression

folder, n, f, k, reps = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
a = np.fromfile(folder + "/design.f64", dtype="<f8").reshape((f, n)).T.copy()  # C order, as users hold it
b = np.fromfile(folder + "/targets.f64", dtype="<f8").reshape((k, n)).T.copy()
times = {"numpy_lstsq": [], "sklearn": []}
x = None
for _ in range(reps):
    t0 = time.process_time()
    x = np.linalg.lstsq(a, b, rcond=None)[0]
    times["numpy_lstsq"].append(time.process_time() - t0)
    t0 = time.process_time()
    LinearRegression(fit_intercept=False).fit(a, b)
    times["sklearn"].append(time.process_time() - t0)
np.asfortranarray(x).T.astype("<f8").tofile(folder + "/x_numpy.f64")  # column-major F x k
for name, t in times.items():
    print(name, " ".join("%.6f" % v for v in t))
