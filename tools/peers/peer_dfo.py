#!/usr/bin/env python3
"""Run stock derivative-free solvers (the peers) on a kedopt study through `kedopt eval`.

usage: peer_dfo.py KEDOPT_BIN STUDY BUDGET [solver ...]     solvers: cobyqa cobyla nomad
                                                             (default: all three)

kedopt is a black box here: the driver starts `KEDOPT_BIN eval STUDY`, reads the free
variables, their bounds and start and the mass cap from `KEDOPT_BIN eval STUDY --describe`,
and sends one design per line (JSON lines; `kedopt eval --help` gives the protocol).

What every solver is given, alike:
  * the variables scaled to [0, 1] by their bounds, the study's start as x0, an initial
    trust-region radius (COBYQA, COBYLA) or frame size (NOMAD) of 0.1 in those units;
  * the objective -F (F = the study's objective in Hz, maximised; a design kedopt cannot
    evaluate counts as F = 0);
  * black-box inequality constraints, >= 0 when satisfied:
      mass       mass_max_kg - mass_kg            [kg]
      clearance  clearance_m - min_clearance_m    [m]   only if --describe has min_clearance_m;
                                                        clearance_m = null counts as -1 m
      f1 floor   min over poses f1 / f1_min_hz - 1         only if --describe has f1_min_hz
      stiffness  min over poses k / stiffness_min - 1      only if --describe has
                 (k: stiffness_lateral_min_n_per_um)       stiffness_min_n_per_um
                 a design kedopt cannot evaluate counts as -1 for both floors
  * BUDGET distinct evaluations at most (repeated points are answered from a cache).
Whether a point is feasible is kedopt's word (the answer's `feasible`), not the driver's.

Prints one JSON line per solver, in the order given:
  {"solver", "best_F" (best feasible F, -Infinity if none), "evals" (distinct evaluations),
   "wall_s", "trace" (best feasible F after each evaluation, -Infinity before the first),
   "best_x" (that design, by study key, or null), "constraints" (the constraints passed)}
tools/peers/compare.py runs it per seed and merges the lines into a solvers report.

Needs Python 3 with numpy scipy cobyqa PyNomadBBO, e.g. from the repository root:
  python3 -m venv .peers && .peers/bin/pip install numpy scipy cobyqa PyNomadBBO
  .peers/bin/python tools/peers/peer_dfo.py target/release/kedopt studies/ci.toml 40 cobyqa
"""
import argparse
import json
import math
import subprocess
import sys
import time

import numpy as np

SOLVERS = ("cobyqa", "cobyla", "nomad")
RADIUS = 0.1               # initial step, in scaled units
NO_CLEARANCE = -1.0        # clearance_m when kedopt reports null (impossible geometry) [m]
NO_MASS_VIOLATION = -1e9   # mass constraint when kedopt reports no mass (unevaluated line) [kg]


class OutOfBudget(Exception):
    """Raised when a solver asks for a new point after BUDGET distinct evaluations."""


class Kedopt:
    """One `kedopt eval` process for one solver run: scaling, cache, trace."""

    def __init__(self, binary, study, budget):
        self.budget = budget
        info = json.loads(subprocess.run([binary, "eval", study, "--describe"], check=True,
                                         stdout=subprocess.PIPE, text=True).stdout)
        variables = info["variables"]
        self.keys = [v["name"] for v in variables]
        self.lower = np.array([v["lower"] for v in variables], dtype=float)
        self.upper = np.array([v["upper"] for v in variables], dtype=float)
        if np.any(self.upper <= self.lower):
            sys.exit(f"{study}: every free variable needs lower < upper")
        start = np.array([v["start"] for v in variables], dtype=float)
        self.z0 = np.clip((start - self.lower) / (self.upper - self.lower), 0.0, 1.0)
        self.mass_max = float(info["mass_max_kg"])
        # older kedopt has no clearance: then the mass is the only constraint
        self.min_clearance = info.get("min_clearance_m")
        self.f1_min = info.get("f1_min_hz")
        self.k_min = info.get("stiffness_min_n_per_um")
        self.constraints = (["mass"] + ([] if self.min_clearance is None else ["clearance"])
                            + ([] if self.f1_min is None else ["f1 floor"])
                            + ([] if self.k_min is None else ["stiffness floor"]))
        self.proc = subprocess.Popen([binary, "eval", study], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True, bufsize=1)
        self.seen = {}             # design (rounded) -> (F, constraint values)
        self.trace = []            # best feasible F after each distinct evaluation
        self.best_F, self.best_x = -math.inf, None

    def design(self, z):
        z = np.clip(np.asarray(z, dtype=float), 0.0, 1.0)
        return self.lower + z * (self.upper - self.lower)

    def ask(self, x):
        self.proc.stdin.write(json.dumps({"x": [float(v) for v in x]}) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"kedopt eval stopped answering (exit status {self.proc.poll()})")
        return json.loads(line)

    def point(self, z):
        """(F, [constraint values]) at scaled point z; evaluates each distinct design once."""
        x = self.design(z)
        key = tuple(round(float(v), 15) for v in x)
        if key in self.seen:
            return self.seen[key]
        if len(self.trace) >= self.budget:
            raise OutOfBudget
        a = self.ask(x)
        F = a.get("objective")
        F = 0.0 if F is None else float(F)
        mass = a.get("mass_kg")
        g = [NO_MASS_VIOLATION if mass is None else self.mass_max - float(mass)]
        if self.min_clearance is not None:
            c = a.get("clearance_m")
            g.append((NO_CLEARANCE if c is None else float(c)) - float(self.min_clearance))
        if self.f1_min is not None:
            f1 = a.get("f1_hz") or []
            g.append(min(f1) / float(self.f1_min) - 1.0 if f1 else -1.0)
        if self.k_min is not None:
            k = a.get("stiffness_lateral_min_n_per_um") or []
            g.append(min(k) / float(self.k_min) - 1.0 if k else -1.0)
        if a.get("feasible") is True and a.get("objective") is not None and F > self.best_F:
            self.best_F, self.best_x = F, dict(zip(self.keys, map(float, x)))
        self.trace.append(self.best_F)
        self.seen[key] = (F, g)
        return self.seen[key]

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def minimise_cobyqa(k, budget):
    import cobyqa
    from scipy.optimize import Bounds, NonlinearConstraint
    n = len(k.z0)
    cobyqa.minimize(lambda z: -k.point(z)[0], k.z0, bounds=Bounds(np.zeros(n), np.ones(n)),
                    constraints=[NonlinearConstraint(lambda z: np.array(k.point(z)[1]), 0, np.inf)],
                    options={"maxfev": budget, "radius_init": RADIUS})


def minimise_cobyla(k, budget):
    from scipy.optimize import Bounds, NonlinearConstraint, minimize
    n = len(k.z0)
    minimize(lambda z: -k.point(z)[0], k.z0, method="COBYLA",
             bounds=Bounds(np.zeros(n), np.ones(n)),
             constraints=[NonlinearConstraint(lambda z: np.array(k.point(z)[1]), 0, np.inf)],
             options={"maxiter": budget, "rhobeg": RADIUS})


def minimise_nomad(k, budget):
    import PyNomad
    n = len(k.z0)

    def blackbox(p):
        try:
            F, g = k.point([p.get_coord(i) for i in range(n)])
        except OutOfBudget:
            return 0           # NOMAD counts it as a failed evaluation and goes on to its end
        # NOMAD's progressive barrier wants constraints <= 0 when satisfied
        p.setBBO(" ".join(repr(v) for v in [-F] + [-c for c in g]).encode())
        return 1

    PyNomad.optimize(blackbox, [float(v) for v in k.z0], [0.0] * n, [1.0] * n,
                     ["BB_OUTPUT_TYPE OBJ" + " PB" * len(k.constraints),
                      f"MAX_BB_EVAL {budget}", f"INITIAL_FRAME_SIZE * {RADIUS}", "SEED 1",
                      "DISPLAY_DEGREE 0"])


def run(binary, study, budget, solver):
    k = Kedopt(binary, study, budget)
    t0 = time.time()
    try:
        {"cobyqa": minimise_cobyqa, "cobyla": minimise_cobyla, "nomad": minimise_nomad}[solver](k, budget)
    except OutOfBudget:
        pass
    wall = time.time() - t0
    k.close()
    return dict(solver=solver, best_F=k.best_F, evals=len(k.trace), wall_s=round(wall, 1),
                trace=k.trace, best_x=k.best_x, constraints=k.constraints)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 usage="peer_dfo.py KEDOPT_BIN STUDY BUDGET [solver ...]")
    ap.add_argument("kedopt", metavar="KEDOPT_BIN", help="the kedopt binary, e.g. target/release/kedopt")
    ap.add_argument("study", metavar="STUDY", help="an optimise study (kedopt eval needs its [optimise] table)")
    ap.add_argument("budget", metavar="BUDGET", type=int, help="distinct evaluations per solver")
    ap.add_argument("solvers", nargs="*", metavar="solver",
                    help="any of: " + " ".join(SOLVERS) + " (default: all)")
    a = ap.parse_args()
    if a.budget < 1:
        ap.error("BUDGET must be at least 1")
    unknown = [s for s in a.solvers if s not in SOLVERS]
    if unknown:
        ap.error(f"unknown solver {' '.join(unknown)} (choose from {' '.join(SOLVERS)})")
    for s in a.solvers or SOLVERS:
        print(json.dumps(run(a.kedopt, a.study, a.budget, s)), flush=True)


if __name__ == "__main__":
    main()
