#!/usr/bin/env python3
"""Independent reference for dsp-bridge/filter/kf_response: the steady-state Kalman filter's
dynamic figures computed with scipy.signal from the design's transition T and gain K.

Nothing here calls the project's code. The steady filter x(k) = (I - K Z) T x(k-1) + K u(k),
y = Z x(k) is written as the state-space system s(k+1) = F s(k) + K u(k), y(k) = Z F s(k) + Z K u(k)
(s(k) = x(k-1)) and handed to scipy.signal: dlti / dstep for the step response, ss2tf for H(z),
freqz for gain and phase, group_delay for the group delay, and a dense freqz scan plus
scipy.optimize.brentq for the -3 dB bandwidth. Step figures use the convention of
docs/filter.md (s(-1) = 0, linear between samples), coded here again with numpy.

Usage (Debian's python with python3-scipy):
  /usr/bin/python3 tests/filter/kf_response_scipy.py --dt 0.01 --n 2 \
      --T 1.023 -0.042 1 0 --K 0.0832 0.0751 --freqs 0.1 1 5
T is row-major n x n. Output: one "key value ..." line per figure (see the end of main).
With --inc the same lines are printed as one entry of tests/filter/kf_response_scipy_figures.inc
(the stored figures test_kf_response checks when scipy is absent):
  build/bin/filter_test_kf_response --gtest_filter=KfResponse.MatchesLiveScipy |
    sed -n 's/^scipy args [^:]*: //p' | xargs -L1 /usr/bin/python3 tests/filter/kf_response_scipy.py --inc
Several designs in one run (one argument line each; outputs separated by "end" lines):
  /usr/bin/python3 tests/filter/kf_response_scipy.py --batch FILE
"""
import sys
import argparse
import numpy as np
import scipy.optimize
import scipy.signal as sg


def figures(argv):
    ap = argparse.ArgumentParser()
    ap.add_argument("--dt", type=float, required=True)
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--T", type=float, nargs="+", required=True)
    ap.add_argument("--K", type=float, nargs="+", required=True)
    ap.add_argument("--freqs", type=float, nargs="*", default=[])
    ap.add_argument("--inc", action="store_true")
    a = ap.parse_args(argv)
    lines = []

    def print(*items):
        lines.append(" ".join(str(x) for x in items))

    n, dt = a.n, a.dt
    T = np.array(a.T, dtype=float).reshape(n, n)
    K = np.array(a.K, dtype=float).reshape(n, 1)
    Z = np.zeros((1, n))
    Z[0, 0] = 1.0
    F = (np.eye(n) - K @ Z) @ T
    A, B, C, D = F, K, Z @ F, Z @ K
    num, den = sg.ss2tf(A, B, C, D)
    num = num[0]
    # ss2tf gives polynomials in z of degree n: H = (num) / (den); num[0] = D.
    dc = float(np.sum(num) / np.sum(den))
    print("dc", repr(dc))
    print("b", *[repr(float(v)) for v in num])
    print("a", *[repr(float(v)) for v in den])
    fs = 1.0 / dt
    for f in a.freqs:
        _, h = sg.freqz(num, den, worN=[f], fs=fs)
        _, gd = sg.group_delay((num, den), w=[f], fs=fs)
        print("freq", repr(f), repr(float(abs(h[0]))), repr(float(np.angle(h[0]))), repr(float(gd[0] * dt)))
    _, gd0 = sg.group_delay((num, den), w=[1e-9 * fs], fs=fs)
    print("group_delay_low", repr(float(gd0[0] * dt)))

    # -3 dB bandwidth: first frequency where |H| <= |H(1)| / sqrt(2).
    level = abs(dc) / np.sqrt(2.0)
    w = np.unique(np.concatenate([np.geomspace(np.pi * 1e-8, np.pi, 20001), np.linspace(0, np.pi, 20001)[1:]]))
    _, h = sg.freqz(num, den, worN=w)
    below = np.nonzero(np.abs(h) <= level)[0]
    if len(below) == 0:
        print("bandwidth", repr(fs / 2), 0)
    else:
        i = below[0]
        lo = w[i - 1] if i > 0 else 0.0
        g = lambda x: abs(sg.freqz(num, den, worN=[x])[1][0]) - level
        root = scipy.optimize.brentq(g, lo, w[i], xtol=1e-15, rtol=1e-13)
        print("bandwidth", repr(root / (2 * np.pi * dt)), 1)

    # Step response and its figures, over enough samples for the transient to fall below 1e-13
    # (from the spectral radius, plus a margin for the powers' transient growth).
    rho = max(abs(np.linalg.eigvals(F)))
    steps = int(np.ceil(np.log(1e-13) / np.log(rho))) + 200 if rho > 1e-3 else 200
    _, (y,) = sg.dstep(sg.dlti(A, B, C, D, dt=dt), n=steps)
    s = y.ravel()
    v = np.concatenate([[0.0], s / dc])  # v[0] is s(-1) = 0; v[i + 1] = s(i)
    t = np.arange(-1, len(s), dtype=float)

    def first_cross(level):
        i = int(np.argmax(v >= level))
        return t[i - 1] + (level - v[i - 1]) / (v[i] - v[i - 1])

    rise = (first_cross(0.9) - first_cross(0.1)) * dt
    out = np.nonzero(np.abs(v - 1.0) > 0.02)[0]
    j = out[-1]
    edge = 1.02 if v[j] > 1.0 else 0.98
    settle = max(0.0, t[j] + (edge - v[j]) / (v[j + 1] - v[j])) * dt
    overshoot = max(0.0, float(v.max()) - 1.0)
    print("step", repr(float(rise)), repr(float(settle)), repr(overshoot))
    print("step_head", *[repr(float(x)) for x in s[:8]])
    if a.inc:
        args = [x for x in argv if x != "--inc"]
        sys.stdout.write('{"%s",\n R"(%s\n)"},\n' % (" ".join(args), "\n".join(lines)))
    else:
        sys.stdout.write("\n".join(lines) + "\n")


def main():
    # --batch FILE: one argument line per design, outputs separated by "end" lines.
    if len(sys.argv) == 3 and sys.argv[1] == "--batch":
        with open(sys.argv[2]) as f:
            for line in f:
                if line.strip():
                    figures(line.split())
                    sys.stdout.write("end\n")
    else:
        figures(sys.argv[1:])


if __name__ == "__main__":
    main()
