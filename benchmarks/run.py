"""Solver comparison benchmark: the exact enumeration against every QP backend.

Run:  python3 benchmarks/run.py [--quick] [--out DIR]

Writes DIR/report.md and DIR/results.json (CPU, package versions, medians and
spreads in microseconds, ratios to daqp's native call, largest deviation from
the exact answer, failures). Only the solve is timed: problems are built and
converted before the timer starts. Each timed call solves one problem; the
median over problems and repeats is reported. Ratios are measured in one run,
side by side, because this 2-core machine drifts by ~30 % between runs.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from importlib import metadata
from pathlib import Path

import numpy as np

import qpslide
from qpslide.methods import enumeration, qp

SIZES = (1, 3, 6, 12, 30)
PACKAGES = (
    "numpy",
    "qpsolvers",
    "daqp",
    "osqp",
    "proxsuite",
    "quadprog",
    "pin",
    "coal",
)


def problems(rng: np.random.Generator, m: int, count: int) -> list[qpslide.HalfSpaces]:
    """Random cones in R^3 (b = 0) with the user's velocity violating some rows."""
    return [qpslide.HalfSpaces(rng.standard_normal((m, 3))) for _ in range(count)]


def time_calls(fn, args_list, repeats: int) -> tuple[np.ndarray, list]:
    """Per-call times [us] of fn(*args) over all args, and the answers (or errors)."""
    times, answers = [], []
    for _ in range(repeats):
        answers = []
        for args in args_list:
            t = time.perf_counter()
            try:
                out = fn(*args)
            except Exception as err:  # a failure is recorded, not dropped
                out = err
            times.append((time.perf_counter() - t) * 1e6)
            answers.append(out)
    return np.array(times), answers


def kernels(names: list[str]) -> dict:
    """The timed callables: one per route, each taking pre-converted inputs."""
    routes = {"enumeration": None}
    for name in names:
        routes[f"{name} (native)"] = qp.get_backend(name)
        routes[f"{name} (qpsolvers)"] = qp.get_backend(f"qpsolvers:{name}")
    return routes


def bench_size(rng, m: int, count: int, repeats: int, routes: dict) -> dict:
    probs = problems(rng, m, count)
    v_us = [rng.standard_normal(3) for _ in probs]
    exact = [qpslide.solve(p, v).velocity for p, v in zip(probs, v_us, strict=True)]
    out = {}
    for route, backend in routes.items():
        if backend is None:
            args = [
                (
                    p.unit_normals.tolist(),
                    p.unit_offsets.tolist(),
                    v.tolist(),
                    1e-9,
                    True,
                )
                for p, v in zip(probs, v_us, strict=True)
            ]
            t, answers = time_calls(enumeration.project3, args, repeats)
        else:
            args = [
                (np.array(p.unit_normals), p.unit_offsets.copy(), v.copy())
                for p, v in zip(probs, v_us, strict=True)
            ]
            t, answers = time_calls(backend, args, repeats)
        failures = sum(isinstance(a, Exception) for a in answers)
        errors = [
            np.linalg.norm(np.asarray(a) - e)
            for a, e in zip(answers, exact, strict=True)
            if not isinstance(a, Exception)
        ]
        out[route] = {
            "median_us": float(np.median(t)),
            "p10_us": float(np.percentile(t, 10)),
            "p90_us": float(np.percentile(t, 90)),
            "max_error": float(max(errors)) if errors else None,
            "failures": failures,
        }
    # the full public call, certificate included, for the record
    for solver in (
        "enumeration",
        *[n for n in ("daqp", "osqp") if n in qp.installed_solvers()],
    ):
        kw = {} if solver == "enumeration" else {"method": "qp", "solver": solver}
        t, _ = time_calls(
            lambda p, v, kw=kw: qpslide.solve(p, v, **kw),
            list(zip(probs, v_us, strict=True)),
            1,
        )
        out[f"solve() {solver}"] = {
            "median_us": float(np.median(t)),
            "p10_us": float(np.percentile(t, 10)),
            "p90_us": float(np.percentile(t, 90)),
            "max_error": None,
            "failures": 0,
        }
    return out


def environment() -> dict:
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {
        "cpu": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "packages": versions,
    }


def report(results: dict) -> str:
    lines = [
        "# qpslide solver benchmark",
        "",
        f"Python {results['env']['python']}, {results['env']['platform']}",
        "",
        "Median time per solve [us] (p10-p90), ratio to daqp's native call, "
        "largest deviation from the exact answer, failures.",
        "",
    ]
    for m, rows in results["sizes"].items():
        ref = rows.get("daqp (native)", {}).get("median_us")
        lines += [
            f"## m = {m}",
            "",
            "| route | median us | p10-p90 | / daqp | max error | failures |",
            "|---|---|---|---|---|---|",
        ]
        for route, r in rows.items():
            ratio = f"{r['median_us'] / ref:.2f}" if ref else "-"
            err = "-" if r["max_error"] is None else f"{r['max_error']:.1e}"
            lines.append(
                f"| {route} | {r['median_us']:.1f} | {r['p10_us']:.1f}-{r['p90_us']:.1f}"
                f" | {ratio} | {err} | {r['failures']} |"
            )
        lines.append("")
    lines += ["## Targets", ""]
    for target, held in results["targets"].items():
        lines.append(f"- {target}: **{'holds' if held else 'does not hold'}**")
    return "\n".join(lines) + "\n"


def targets(sizes: dict) -> dict:
    def ratio(m):
        rows = sizes[m]
        return rows["enumeration"]["median_us"] / rows["daqp (native)"]["median_us"]

    out = {}
    for m in (1, 3, 6):
        if m in sizes:
            out[
                f"enumeration faster than daqp native at m = {m} (ratio {ratio(m):.2f})"
            ] = ratio(m) < 1
    if 12 in sizes:
        out[
            f"enumeration within 2x of daqp native at m = 12 (ratio {ratio(12):.2f})"
        ] = ratio(12) <= 2
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few problems (for CI)")
    parser.add_argument("--out", type=Path, default=Path("benchmark-results"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    count, repeats = (50, 2) if args.quick else (400, 5)
    rng = np.random.default_rng(args.seed)
    names = [
        n for n in ("daqp", "osqp", "proxqp", "quadprog") if n in qp.installed_solvers()
    ]
    routes = kernels(names)
    sizes = {m: bench_size(rng, m, count, repeats, routes) for m in SIZES}
    results = {
        "env": environment(),
        "count": count,
        "repeats": repeats,
        "sizes": sizes,
        "targets": targets(sizes),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(results, indent=2))
    (args.out / "report.md").write_text(report(results))
    print(report(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
