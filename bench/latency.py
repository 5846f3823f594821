"""Latency of the trajectory NLP on the seed 000 reference case (6 segments, one obstacle);
with ``plan``, of the whole HTTP plan instead (see :func:`end_to_end`).

    python bench/latency.py [N]          the NLP alone, N cached solves (default 30)
    python bench/latency.py plan [N] [METHOD]   the HTTP plan, N near repeats a case (default
                                                20), method shape with ZVD or METHOD

Prints: cold time (NLP builds + first solve), median and 95th percentile of cached solves from
the same initial guess as the planner solves (staged: the coarse NLP, then the full one; target:
100 ms median on a 2-core machine), the full NLP alone from the guess as a ratio in the same run,
where a staged solve spends its time (function evaluations against IPOPT's own, per stage,
and IPOPT's own timers: its linear systems against the rest), the staged solve with each
linear solver the bundled IPOPT has, the motion time with every capsule and with the arm links
only (the seed's 2.7 s checked only the arm links), and the same NLP solved by scipy's SLSQP
with the same exact CasADi derivatives (the seed's SQP baseline), as a speed ratio in the same
run.
"""

from __future__ import annotations

import math
import pathlib
import re
import statistics
import sys
import tempfile
import time

import casadi as ca
import numpy as np
from scipy.optimize import minimize

import robots
from planner import defaults, guess, nlp
from planner.geometry import Capsule
from robots.base import ContainerPose

N_CACHED = 30


def reference():
    robot = robots.get("pa10")
    lim = nlp.Limits.of(robot)
    q0 = robot.ik(ContainerPose(np.array([0.3, -1.0, 0.2]), -math.pi / 2))
    qf = robot.ik(ContainerPose(np.array([0.7, 0.5, 0.2]), 0.0), reference=q0)
    obs = (Capsule(np.array([0.5, -0.3, 0.0]), np.array([0.5, -0.3, 1.0]), 0.05),)
    return robot, lim, q0, qf, obs


def best_time(robot, lim, q0, qf, obs, capsules=None, floor=0.0):
    shape = nlp.Shape(robot.name, 6, len(obs), checked_capsules=capsules)
    prob = nlp.Problem(q0, qf, obs, lim, floor=floor)
    best = math.inf
    for _name, g in guess.candidates(robot, q0, qf, 6, lim.velocity, lim.jerk, obs):
        sol = nlp.solve_staged(robot, shape, prob, g)
        if sol.stats.success:
            best = min(best, sol.trajectory.duration)
    return best


def slsqp(built: nlp.BuiltNLP, prob: nlp.Problem, g):
    """The same NLP through scipy SLSQP with CasADi's exact gradients and Jacobians."""
    p = built.parameters(prob)
    f_fn = built.solver.get_function("nlp_f")
    grad_f = built.solver.get_function("nlp_grad_f")
    g_fn = built.solver.get_function("nlp_g")
    jac_g = built.solver.get_function("nlp_jac_g")
    lbx, ubx, lbg, ubg = built.bounds(prob)
    x0 = np.clip(built.pack(g), lbx, ubx)
    eq = np.flatnonzero(lbg == ubg)
    lo = np.flatnonzero((lbg > -np.inf) & (lbg != ubg))
    hi = np.flatnonzero((ubg < np.inf) & (lbg != ubg))

    def gv(xx):
        return np.asarray(g_fn(xx, p)).ravel()

    def jac(xx):
        return np.asarray(jac_g(xx, p)[1].full())

    cons = [
        {"type": "eq", "fun": lambda xx: gv(xx)[eq] - lbg[eq], "jac": lambda xx: jac(xx)[eq]},
        {"type": "ineq", "fun": lambda xx: gv(xx)[lo] - lbg[lo], "jac": lambda xx: jac(xx)[lo]},
        {"type": "ineq", "fun": lambda xx: ubg[hi] - gv(xx)[hi], "jac": lambda xx: -jac(xx)[hi]},
    ]
    t0 = time.perf_counter()
    res = minimize(
        lambda xx: float(f_fn(xx, p)),
        x0,
        jac=lambda xx: np.asarray(grad_f(xx, p)[1]).ravel(),
        bounds=list(zip(lbx, ubx, strict=True)),
        constraints=cons,
        method="SLSQP",
        options={"maxiter": 300, "ftol": 1e-8},
    )
    elapsed = time.perf_counter() - t0
    viol = built.worst_violation(res.x, prob)
    ok = res.success and (viol is None or viol.amount < 1e-5)
    return elapsed, ok, float(np.sum(res.x[: built.n] * nlp.VARIABLE_SCALE["h"])), res.nit


def main() -> None:
    robot, lim, q0, qf, obs = reference()
    prob = nlp.Problem(q0, qf, obs, lim)
    cands = guess.candidates(robot, q0, qf, 6, lim.velocity, lim.jerk, obs)
    name, g = cands[0]
    shape = nlp.Shape(robot.name, 6, 1)
    t0 = time.perf_counter()
    built, _ = nlp.get(robot, shape)
    nlp.get(robot, nlp.coarse(shape))
    build = time.perf_counter() - t0
    first = nlp.solve_staged(robot, shape, prob, g)
    cold = time.perf_counter() - t0
    staged, direct = [], []
    for _ in range(N_CACHED):
        staged.append(nlp.solve_staged(robot, shape, prob, g).stats.solve_time)
        one = built.solve(prob, g)
        direct.append(one.stats.solve_time)
    med = statistics.median(staged)
    p95 = float(np.percentile(staged, 95))
    print(
        f"reference case, 6 segments, guess '{name}': staged solve (coarse NLP, then the full "
        f"one) {first.stats.iterations} IPOPT iterations in all, motion time "
        f"{first.trajectory.duration:.3f} s; the full NLP alone from the guess: "
        f"{one.stats.iterations} iterations, motion time {one.trajectory.duration:.3f} s"
    )
    print("| measure | value |")
    print("|---|---|")
    print(f"| NLP builds (coarse and full) | {build:.3f} s |")
    print(f"| cold (builds + first solve) | {cold:.3f} s |")
    print(f"| cached solve, median of {N_CACHED} | {med * 1000:.0f} ms (target 100 ms) |")
    print(f"| cached solve, 95th percentile | {p95 * 1000:.0f} ms |")
    d_med = statistics.median(direct)
    print(f"| the full NLP alone from the guess, median | {d_med * 1000:.0f} ms |")
    print(f"| speed ratio full alone / staged (median) | {d_med / med:.2f} |")
    sq_time, sq_ok, sq_T, sq_it = slsqp(built, prob, g)
    print(
        f"| SLSQP, same NLP and derivatives | {sq_time:.3f} s, {sq_it} iterations, "
        f"{'converged' if sq_ok else 'not converged'}, motion {sq_T:.3f} s |"
    )
    print(f"| speed ratio SLSQP / IPOPT (median) | {sq_time / med:.1f} |")
    breakdown(robot, shape, prob, g)
    linear_solvers(robot, shape, prob, g)
    all_caps = best_time(robot, lim, q0, qf, obs)
    arm_only = best_time(robot, lim, q0, qf, obs, capsules=("upper_arm", "forearm"))
    arm_no_floor = best_time(
        robot, lim, q0, qf, obs, capsules=("upper_arm", "forearm"), floor=-np.inf
    )
    print()
    print("| capsules checked (best of the structured guesses) | motion time |")
    print("|---|---|")
    print("| seed 000 (arm links only, SQP) | 2.7 s |")
    print(f"| arm links only, no floor | {arm_no_floor:.3f} s |")
    print(f"| arm links only, floor at z = 0 | {arm_only:.3f} s |")
    print(f"| every capsule (arm, hand, container), floor at z = 0 | {all_caps:.3f} s |")
    spec_lb = max(bound(d, v, j) for d, v, j in zip(qf - q0, lim.velocity, lim.jerk, strict=True))
    print(
        f"| no obstacle at all (jerk-limited lower bound {spec_lb:.3f} s) | "
        f"{best_time(robot, lim, q0, qf, ()):.3f} s |"
    )


def breakdown(robot, shape, prob, g, runs: int = 10) -> None:
    """Where a cached staged solve spends its time, stage by stage (medians of ``runs``):
    CasADi's function evaluations against IPOPT's own work (linear algebra, line search)."""
    rough, _ = nlp.get(robot, nlp.coarse(shape))
    full, _ = nlp.get(robot, shape)
    rows = {"coarse": [], "full": []}
    for _ in range(runs):
        pre = rough.solve(prob, g)
        rows["coarse"].append(pre.stats)
        rows["full"].append(full.solve(prob, pre.trajectory).stats)
    print()
    print(
        "| stage (median of 10) | iterations | solve [ms] | function evaluations [ms] | "
        "IPOPT's own [ms] | per iteration [ms] |"
    )
    print("|---|---|---|---|---|---|")
    for name, stats in rows.items():
        total = statistics.median(s.solve_time for s in stats) * 1000
        evals = statistics.median(s.eval_time for s in stats) * 1000
        its = stats[0].iterations
        print(
            f"| {name} | {its} | {total:.0f} | {evals:.0f} | {total - evals:.0f} | "
            f"{total / max(its, 1):.1f} |"
        )
    print()
    print(
        "IPOPT's own timers, median of 5 solves (print_timing_statistics) [ms]: the function "
        "evaluations (CasADi), the linear systems (MUMPS) and the rest (line search, barrier "
        "updates, bookkeeping)"
    )
    print("| stage | whole algorithm | function evaluations | linear systems | rest |")
    print("|---|---|---|---|---|")
    pre = rough.solve(prob, g)
    own = 0.0
    for name, built, start in (("coarse", rough, g), ("full", full, pre.trajectory)):
        t = ipopt_timers(built, prob, start)
        whole, evals, linear = (
            t[k] for k in ("OverallAlgorithm", "Function Evaluations", "PDSystemSolverTotal")
        )
        rest = whole - evals - linear
        own += linear + rest
        print(f"| {name} | {whole:.0f} | {evals:.0f} | {linear:.0f} | {rest:.0f} |")
    print(
        f"IPOPT's own work of the two stages (linear systems and the rest, without CasADi's "
        f"functions): {own:.0f} ms, against the 100 ms target for the whole solve"
    )


def like_planner(built: nlp.BuiltNLP, **extra) -> ca.Function:
    """IPOPT on ``built``'s NLP with the planner solver's options and its own Hessian, Jacobian
    and gradient functions, changed by ``extra`` (IPOPT options without the prefix)."""
    opts = {k: v for k, v in built._opts.items() if k != "iteration_callback"}
    if extra.get("linear_solver", "mumps") != "mumps":
        opts = {k: v for k, v in opts.items() if not k.startswith("ipopt.mumps")}
    for k, name in (("hess_lag", "hess_l"), ("jac_g", "jac_g"), ("grad_f", "grad_f")):
        opts[k] = built.solver.get_function(f"nlp_{name}")
    opts.update({f"ipopt.{k}": v for k, v in extra.items()})
    return ca.nlpsol("like_planner", "ipopt", built._problem, opts)


def run(solver: ca.Function, built: nlp.BuiltNLP, prob: nlp.Problem, start) -> float:
    """[s] wall time of one solve of ``solver`` (made by like_planner) from ``start``."""
    lbx, ubx, lbg, ubg = built.bounds(prob)
    x0 = np.clip(built.pack(start), lbx, ubx)
    t0 = time.perf_counter()
    solver(x0=x0, p=built.parameters(prob), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    return time.perf_counter() - t0


def linear_solvers(robot, shape, prob, g, runs: int = 5) -> None:
    """The staged solve with each sparse linear solver this IPOPT build has (CasADi's wheel:
    MUMPS, the planner's, and SPRAL; HSL's and Pardiso are not in it), median of ``runs``."""
    stages = [nlp.get(robot, nlp.coarse(shape))[0], nlp.get(robot, shape)[0]]
    coarse_solution = stages[0].solve(prob, g).trajectory
    print()
    print("| IPOPT's linear solver | staged solve, median of 5 [ms] | / MUMPS | iterations |")
    print("|---|---|---|---|")
    base = None
    for name in ("mumps", "spral"):
        solvers = [like_planner(b, linear_solver=name) for b in stages]
        pairs = list(zip(solvers, stages, (g, coarse_solution), strict=True))
        times = [sum(run(s, b, prob, start) for s, b, start in pairs) for _ in range(runs)]
        med = statistics.median(times) * 1000
        base = base or med
        its = "+".join(str(s.stats()["iter_count"]) for s in solvers)
        print(f"| {name} | {med:.0f} | {med / base:.2f} | {its} |")


def ipopt_timers(built: nlp.BuiltNLP, prob: nlp.Problem, start, runs: int = 5) -> dict:
    """IPOPT's own wall-clock timers [ms] of solves of ``built``'s NLP from ``start``, with the
    same options and Hessian as the planner's solver: the median of ``runs`` solves, each read
    from IPOPT's output file after it."""
    runs_found = []
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "ipopt.out"
        solver = like_planner(
            built, print_timing_statistics="yes", output_file=str(out), file_print_level=3
        )
        for _ in range(runs):
            run(solver, built, prob, start)
            found = re.findall(r"^ *([A-Za-z ]+?)\.+: .*wall: +([0-9.]+)\)", out.read_text(), re.M)
            runs_found.append({k.strip(): 1000 * float(v) for k, v in found})
    return {k: statistics.median(r[k] for r in runs_found) for k in runs_found[-1]}


def bound(d, v, j):
    d = abs(d)
    if d >= 2 * v**1.5 / j**0.5:
        return d / v + 2 * math.sqrt(v / j)
    return 4 * (d / (2 * j)) ** (1 / 3)


EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def _server(library: int):
    """A real uvicorn server of the service on a free port (its robots and NLP defaults built
    at start), with SLOSH_LIBRARY=library; returns (process, base URL) once /healthz is 200."""
    import os
    import socket
    import subprocess

    import httpx

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    env = {**os.environ, "SLOSH_LIBRARY": str(library)}
    cmd = [sys.executable, "-m", "uvicorn", "api.app:app", "--port", str(port)]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    for _ in range(1200):
        try:
            if httpx.get(url + "/healthz", timeout=1.0).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    proc.kill()
    raise RuntimeError("the server did not become ready")


def _cases(method: str = "shape") -> dict:
    """The reference case (method shape, ZVD, or ``method`` with its defaults) with the seed 000
    container and with the 0.2 m pendulum of seed 000 sec. 3.1."""
    import json

    ref = json.loads((EXAMPLES / "reference.json").read_text())
    if method != "shape":
        ref = {**ref, "suppression": {"method": method}}
    pend = {**ref, "liquid": {"pendulum": {"length": 0.2}}}
    return {"seed 000 container": ref, "pendulum L = 0.2 m": pend}


def _moved(req: dict, rng) -> dict:
    """The request with its goal moved by up to 5 mm in x and y (no two alike)."""
    goal = {**req["goal"], "position": list(req["goal"]["position"])}
    for axis in (0, 1):
        goal["position"][axis] += float(rng.uniform(-0.005, 0.005))
    return {**req, "goal": goal, "deadline": 60}


def _posts(url: str, req: dict, n: int, rng) -> list[dict]:
    import httpx

    out = []
    with httpx.Client(base_url=url, timeout=120.0) as c:
        for i in range(n + 1):
            t0 = time.perf_counter()
            r = c.post("/v1/plans", json=_moved(req, rng) if i else {**req, "deadline": 60})
            wall = time.perf_counter() - t0
            body = r.json()
            warm = any("warm-started" in n for n in body.get("notes", []))
            out.append({"wall": wall, "status": r.status_code, "warm": warm, **body})
    return out


def end_to_end(n: int, method: str = "shape") -> None:
    """The HTTP plan of the reference case (with ``method``) on a real server after its
    warm-up: the case once,
    then ``n`` near repeats, each goal moved by up to 5 mm (seeded), on a server that keeps no
    solved plans (SLOSH_LIBRARY=0, the baseline: every plan from its guesses) and on one with
    the default library (a repeat warm-starts from the nearest solved plan). Prints the wall
    time (median, 95th percentile, the two slowest repeats) and the response's stage timings
    (medians) of the repeats, their motion times and residuals, and the ratio to the
    baseline."""
    rows = {}
    for library in (0, defaults.LIBRARY_SIZE):
        proc, url = _server(library)
        try:
            for name, req in _cases(method).items():
                rows[name, library] = _posts(url, req, n, np.random.default_rng(7))
        finally:
            proc.terminate()
            proc.wait(30)
    print(f"method {method}")
    print(
        "| case | library | repeats 200 | warm | wall median [s] | wall p95 [s] | / no library "
        "| ik | nlp | suppression | simulation | motion median [s] | residual median [deg] "
        "| slowest repeats [s] (#) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in _cases(method):
        base = None
        for library in (0, defaults.LIBRARY_SIZE):
            rep = rows[name, library][1:]
            ok = [r for r in rep if r["status"] == 200]
            wall = [r["wall"] for r in ok]
            med = statistics.median(wall)
            base = base or med
            p95 = float(np.percentile(wall, 95))

            def stage(k, ok=ok):
                return statistics.median(r["timings"][k] for r in ok)

            motion = statistics.median(r["metrics"]["motion_time"] for r in ok)
            resid = statistics.median(r["metrics"]["residual_sway_deg"] for r in ok)
            # the repeats behind the 95th percentile, numbered from 1 as the seeded goals are
            slow = sorted(range(len(rep)), key=lambda i: -rep[i]["wall"])[:2]
            slowest = ", ".join(f"{rep[i]['wall']:.2f} ({i + 1})" for i in slow)
            print(
                f"| {name} | {library} | {len(ok)} of {len(rep)} | {sum(r['warm'] for r in ok)} "
                f"| {med:.3f} | {p95:.3f} | {med / base:.3f} | {stage('ik'):.3f} "
                f"| {stage('nlp'):.3f} | {stage('suppression'):.3f} | {stage('simulation'):.3f} "
                f"| {motion:.3f} | {resid:.4f} | {slowest} |"
            )


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "plan":
        n = int(sys.argv[2]) if len(sys.argv) > 2 else 20
        end_to_end(n, sys.argv[3] if len(sys.argv) > 3 else "shape")
    else:
        N_CACHED = int(sys.argv[1]) if len(sys.argv) > 1 else N_CACHED
        main()
