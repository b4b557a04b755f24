#!/usr/bin/env python3
"""Run stock derivative-free solvers (the peers) from the starts of a solvers report and merge
them into it.

usage: tools/peers/compare.py REPORT_DIR [--budget N] [--solvers cobyqa cobyla nomad]
                              [--driver tools/peers/peer_dfo.py] [--python PY]
                              [--kedopt target/release/kedopt]

REPORT_DIR is the output of `kedopt run` on a solvers study (e.g. reports/solvers): it holds
results.json and starts/seed-N.toml, one optimise study per seed that starts where kedopt's
runs of that seed start. For every seed and solver this runs the driver (by default
peer_dfo.py beside this script, which drives `kedopt eval` as a black box: scaled variables,
the mass cap and, where kedopt reports one, the clearance as black-box constraints), writes
REPORT_DIR/peers.json, and calls `kedopt report REPORT_DIR` to merge and re-render.
The driver needs numpy scipy cobyqa PyNomadBBO; its header gives the install line.
"""
import argparse, glob, json, math, os, re, shlex, subprocess, sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dir")
    ap.add_argument("--budget", type=int, help="default: the solvers study's budget")
    ap.add_argument("--solvers", nargs="+", default=["cobyqa", "cobyla", "nomad"])
    ap.add_argument("--driver", default=os.path.join(os.path.dirname(__file__), "peer_dfo.py"))
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--kedopt", default="target/release/kedopt")
    a = ap.parse_args()
    res = json.load(open(os.path.join(a.dir, "results.json")))
    if res.get("kind") != "solvers":
        sys.exit(f"{a.dir}/results.json is not a solvers report")
    budget = a.budget or res["budget"]
    starts = sorted(glob.glob(os.path.join(a.dir, "starts", "seed-*.toml")),
                    key=lambda p: int(re.findall(r"seed-(\d+)", p)[0]))
    if not starts:
        sys.exit(f"no {a.dir}/starts/seed-N.toml: rerun the solvers study with this kedopt")
    versions = []
    for mod, name in [("cobyqa", "cobyqa"), ("scipy", "scipy"), ("PyNomad", "PyNomadBBO")]:
        try:
            v = subprocess.run([a.python, "-c", f"import importlib.metadata as m; print(m.version('{name}'))"],
                               capture_output=True, text=True, check=True).stdout.strip()
            versions.append(f"{name} {v}")
        except subprocess.CalledProcessError:
            pass
    runs = []
    for path in starts:
        seed = int(re.findall(r"seed-(\d+)", path)[0])
        for solver in a.solvers:
            print(f"{solver} seed {seed} ...", file=sys.stderr, flush=True)
            out = subprocess.run([a.python, a.driver, a.kedopt, path, str(budget), solver],
                                 capture_output=True, text=True, check=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            # the trace is the best feasible F after each distinct evaluation (-inf before the
            # first feasible one): keep its improvements
            conv, last = [], -math.inf
            for i, b in enumerate(r["trace"]):
                if b > last and math.isfinite(b):
                    conv.append([i + 1, b])
                    last = b
            best = r["best_F"] if math.isfinite(r["best_F"]) else None
            runs.append(dict(solver=solver, seed=seed, final_hz=best, evaluations=r["evals"],
                             wall_s=r["wall_s"], convergence=conv))
            print(f"  F = {best} after {r['evals']} evaluations", file=sys.stderr)
    cmd = " ".join(shlex.quote(x) for x in ["tools/peers/compare.py", a.dir, "--budget", str(budget),
                                            "--solvers", *a.solvers])
    peers = dict(command=cmd, tool=f"{os.path.basename(a.driver)}: " + ", ".join(versions),
                 budget=budget, runs=runs)
    with open(os.path.join(a.dir, "peers.json"), "w") as f:
        json.dump(peers, f, indent=1)
    subprocess.run([a.kedopt, "report", a.dir], check=True)


if __name__ == "__main__":
    main()
